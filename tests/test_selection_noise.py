"""experiments/train/selection_noise.py: chosen candidates flown again with select's --repeats in a
scratch folder (the run untouched); each candidate's difference from the best paired by repeat (the best's
own is 0 ± 0); missing snapshots and too few repeats refused by name, exit 2."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from cacda_bench.train.trainer import SNAPSHOTS, Trainer
from tests.tiny import load_experiment, tiny_config


def _script() -> Any:
    return load_experiment("train/selection_noise.py")


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("noise") / "run"
    Trainer(tiny_config(budget=1200, eval_every=1, snapshots=True), out).run()
    return out


def _tree(run: Path) -> dict[str, bytes]:
    return {str(p.relative_to(run)): p.read_bytes() for p in sorted(run.rglob("*")) if p.is_file()}


def test_candidates_are_scored_by_repeat_and_paired_against_the_best(run: Path, tmp_path: Path) -> None:
    its = sorted(int(p.stem[4:]) for p in (run / SNAPSHOTS).glob("iter*.pt"))
    assert len(its) >= 2
    before = _tree(run)
    argv = [str(run), "--iterations", *map(str, its), "--repeats", "3", "--name", "tiny", "--out",
            str(tmp_path), "--", "--scenes", "stage2", "--sampled", "1", "--max-steps", "40"]
    assert _script().main(argv) == 0
    assert _tree(run) == before  # the run is not touched
    r = json.loads((tmp_path / "selection_noise_tiny.json").read_text())
    rows = {row["iteration"]: row for row in r["rows"]}
    assert sorted(rows) == its and r["selection"]["repeats"] == 3
    best = max(rows.values(), key=lambda row: row["score"])
    assert (best["minus_best"], best["minus_best_se"]) == (0.0, 0.0)
    for row in rows.values():
        assert len(row["scores"]) == 3 and row["score"] == pytest.approx(sum(row["scores"]) / 3)
        diffs = [a - b for a, b in zip(row["scores"], best["scores"], strict=True)]
        assert row["minus_best"] == pytest.approx(sum(diffs) / 3) and row["minus_best"] <= 1e-12
    assert "| iteration |" in (tmp_path / "selection_noise_tiny.md").read_text()


def test_missing_snapshots_and_single_repeats_are_refused_by_name(run: Path, tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture) -> None:
    base = [str(run), "--name", "bad", "--out", str(tmp_path)]
    assert _script().main([*base, "--iterations", "99999"]) == 2
    assert "--iterations 99999:" in capsys.readouterr().err
    assert _script().main([*base, "--iterations", "1", "--repeats", "1"]) == 2
    assert "--repeats 1: a standard error needs at least 2" in capsys.readouterr().err
    assert not list(tmp_path.glob("selection_noise_bad*"))
