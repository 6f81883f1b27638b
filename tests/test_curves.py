"""Fig. 4-style training curves (train/curves.py): the moving average keeps a constant and shortens the
series by its window; one line per run and stage, one colour per run, stage 1 dash-dotted, stage 2
solid, later stages dotted then dashed in the order trained; iterations without a finished episode are
left out, and a run with none still gets its figure."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cacda_bench.train import curves


def _metrics(path: Path, stages: list[tuple[str, int]], ret: float = 1.0) -> Path:
    rows, episodes = [], 0
    for stage, n in stages:
        for _ in range(n):
            episodes += 10
            rows.append({"stage": stage, "episodes_total": episodes, "episode_return_mean": ret})
    rows.append({"stage": stages[-1][0], "episodes_total": episodes, "episode_return_mean": float("nan")})
    path.write_text("".join(json.dumps(r) + "\n" for r in rows) + "\n")
    return path


def test_the_moving_average_keeps_a_constant_and_drops_window_minus_one_points() -> None:
    x = np.full(25, 3.0)
    assert np.array_equal(curves.moving_average(x, 10), np.full(16, 3.0))
    short = np.arange(4.0)
    assert curves.moving_average(short, 10) is short  # shorter than the window: as it is
    assert curves.moving_average(np.arange(5.0), 2).tolist() == [0.5, 1.5, 2.5, 3.5]


def _figure(monkeypatch: pytest.MonkeyPatch) -> list[Any]:
    import matplotlib.pyplot as plt

    figures: list[Any] = []
    monkeypatch.setattr(plt, "close", figures.append)  # the figure as plot_runs leaves it
    return figures


def test_one_line_per_run_and_stage_styled_by_stage(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    crl = _metrics(tmp_path / "crl.jsonl", [("stage1", 12), ("stage2", 12), ("stage2_rotate", 12),
                                             ("stage2_rotate_shift5", 12)])
    drl = _metrics(tmp_path / "drl.jsonl", [("stage2", 15)])
    figures = _figure(monkeypatch)
    curves.plot_runs({"CRL": crl, "DRL": drl}, tmp_path / "out" / "curve.png", window=10)
    assert (tmp_path / "out" / "curve.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    (fig,) = figures
    lines = fig.axes[0].get_lines()
    got = [(ln.get_label(), ln.get_linestyle(), ln.get_color(), len(ln.get_xdata())) for ln in lines]
    assert got == [("CRL (stage1)", "-.", "C0", 3), ("CRL (stage2)", "-", "C0", 3),
                   ("CRL (stage2_rotate)", ":", "C0", 3), ("CRL (stage2_rotate_shift5)", "--", "C0", 3),
                   ("DRL (stage2)", "-", "C1", 6)]  # the NaN rows left out, each stage averaged on its own
    assert np.allclose(lines[-1].get_ydata(), 1.0)


def test_a_run_without_finished_episodes_gets_its_figure(tmp_path: Path,
                                                         monkeypatch: pytest.MonkeyPatch) -> None:
    empty = tmp_path / "m.jsonl"
    empty.write_text(json.dumps({"stage": "stage2", "episodes_total": 0, "episode_return_mean": float("nan")})
                     + "\n")
    figures = _figure(monkeypatch)
    curves.plot_runs({"PPO-NC": empty}, tmp_path / "curve.png")
    (fig,) = figures
    assert not fig.axes[0].get_lines()
    assert [t.get_text() for t in fig.axes[0].texts] == ["no finished episodes yet"]
    assert (tmp_path / "curve.png").is_file()
