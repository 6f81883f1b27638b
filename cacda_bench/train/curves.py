"""Fig. 4-style training curves from a run's metrics.jsonl."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np


def load_metrics(path: Path) -> list[dict]:
    return [json.loads(r) for r in path.read_text().splitlines() if r.strip()]


def moving_average(x: np.ndarray, k: int) -> np.ndarray:
    if len(x) < k:
        return x
    return np.convolve(x, np.ones(k) / k, mode="valid")


def plot_runs(runs: dict[str, Path], out: Path, window: int = 10) -> None:
    """One line per run and stage: mean episode return (moving average) against episodes. Stage 1
    dash-dotted, stage 2 solid, later stages (another 2-D model, train/trainer.py) dotted."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    for label, path in runs.items():
        rows = load_metrics(path)
        stages = list(dict.fromkeys(x["stage"] for x in rows))  # in the order trained
        for stage in stages:
            style = "-." if stage == "stage1" else "-" if stage == "stage2" else ":"
            r = [x for x in rows if x["stage"] == stage and np.isfinite(x["episode_return_mean"])]
            if not r:
                continue
            ep = np.array([x["episodes_total"] for x in r], dtype=float)
            ret = moving_average(np.array([x["episode_return_mean"] for x in r]), window)
            ax.plot(ep[len(ep) - len(ret):], ret, style, label=f"{label} ({stage})")
    ax.set_xlabel("episodes (UAV episodes finished)")
    ax.set_ylabel(f"mean episode reward (moving average of {window} iterations)")
    ax.grid(alpha=0.3)
    if ax.lines:
        ax.legend()
    else:
        ax.text(0.5, 0.5, "no finished episodes yet", ha="center", transform=ax.transAxes)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
