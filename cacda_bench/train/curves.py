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


LATER_STYLES = (":", "--", (0, (3, 1, 1, 1)), (0, (1, 3)))  # stages after stage 2, in the order trained


def plot_runs(runs: dict[str, Path], out: Path, window: int = 10) -> None:
    """One line per run and stage: mean episode return (moving average) against episodes. One
    colour per run; stage 1 dash-dotted, stage 2 solid, later stages (other 2-D models or layouts,
    train/trainer/) dotted and dashed in the order trained; the legend beside the axes."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(10, 4.5))
    for n, (label, path) in enumerate(runs.items()):
        rows = load_metrics(path)
        stages = list(dict.fromkeys(x["stage"] for x in rows))  # in the order trained
        later = [st for st in stages if st not in ("stage1", "stage2")]
        for stage in stages:
            style = ("-." if stage == "stage1" else "-" if stage == "stage2"
                     else LATER_STYLES[later.index(stage) % len(LATER_STYLES)])
            r = [x for x in rows if x["stage"] == stage and np.isfinite(x["episode_return_mean"])]
            if not r:
                continue
            ep = np.array([x["episodes_total"] for x in r], dtype=float)
            ret = moving_average(np.array([x["episode_return_mean"] for x in r]), window)
            ax.plot(ep[len(ep) - len(ret):], ret, linestyle=style, color=f"C{n}", label=f"{label} ({stage})")
    ax.set_xlabel("episodes (UAV episodes finished)")
    ax.set_ylabel(f"mean episode reward\n(moving average of {window} iterations)")
    ax.grid(alpha=0.3)
    if ax.lines:
        ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    else:
        ax.text(0.5, 0.5, "no finished episodes yet", ha="center", transform=ax.transAxes)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=120)
    plt.close(fig)
