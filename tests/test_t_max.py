"""The batch per update (`python -m cacda_bench.train METHOD --t-max N`, T_max of Algorithm 1, Table 2:
8000 samples): every iteration collects at least N samples (a resume with another N trains the rest as a new
stage collecting N: the table of test_stage_settings.py); a T_max below one sample is refused by name."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cacda_bench.errors import UserInputError
from cacda_bench.train.__main__ import main as train_main
from cacda_bench.train.trainer import METRICS, Trainer
from tests.tiny import tiny_config


def _tiny(t_max: int, budget: int = 800) -> object:
    return tiny_config(budget=budget, t_max=t_max)


def _batches(out: Path) -> list[tuple[str, int]]:
    """(stage, samples it collected) of every iteration in the run's metrics."""
    rows = [json.loads(r) for r in (out / METRICS).read_text().splitlines() if r]
    totals = [0] + [r["samples_total"] for r in rows]
    return [(r["stage"], b - a) for r, a, b in zip(rows, totals[:-1], totals[1:], strict=True)]


@pytest.mark.parametrize("t_max", [300, 500])
def test_every_iteration_collects_at_least_t_max_samples(t_max: int, tmp_path: Path) -> None:
    t = Trainer(_tiny(t_max, budget=1500), tmp_path / "run")  # type: ignore[arg-type]
    t.run()
    batches = [n for _, n in _batches(tmp_path / "run")]
    assert len(batches) >= 2 and sum(batches) == t.samples >= 1500
    # the last step of every UAV completes the batch: never a whole step more than T_max
    assert all(t_max <= n < t_max + t.sim.E * t.sim.N for n in batches)


@pytest.mark.parametrize("t_max", [0, -8000])
def test_bad_t_max_is_refused_by_name(t_max: int, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(UserInputError, match=r"--t-max .*: expected at least 1 sample per iteration"):
        Trainer(_tiny(t_max), Path("/nonexistent/x"))  # type: ignore[arg-type]
    assert train_main(["ppo-nc", "--t-max", str(t_max), "--out", "/nonexistent/x"]) == 2
    assert f"--t-max {t_max}: expected at least 1 sample per iteration" in capsys.readouterr().err
