"""The batch per update (`python -m cacda_bench.train METHOD --t-max N`, T_max of Algorithm 1, Table 2:
8000 samples): every iteration collects at least N samples; a resume with another N ends the stage where
it is and trains the rest of the budget as a new stage "<stage>_tmaxN" (before that rule a resume took
the new N silently, for the whole run's record); a T_max below one sample is refused by name."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cacda_bench.errors import UserInputError
from cacda_bench.policies.files import read_checkpoint
from cacda_bench.train.__main__ import main as train_main
from cacda_bench.train.trainer import CHECKPOINT, METRICS, Trainer
from tests.tiny import tiny_config


def _tiny(t_max: int, budget: int = 800) -> object:
    return tiny_config(budget=budget, t_max=t_max)


def _batches(out: Path) -> list[tuple[str, int]]:
    """(stage, samples it collected) of every iteration in the run's metrics."""
    rows = [json.loads(r) for r in (out / METRICS).read_text().splitlines() if r]
    totals = [0] + [r["samples_total"] for r in rows]
    return [(r["stage"], b - a) for r, a, b in zip(rows, totals[:-1], totals[1:], strict=True)]


def test_resume_with_another_t_max_trains_the_rest_as_a_new_stage(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    Trainer(_tiny(400), out).run()  # type: ignore[arg-type]
    t = Trainer(_tiny(800, budget=2400), out)  # type: ignore[arg-type]
    t.load(out / CHECKPOINT)
    assert [(s.name, s.t_max) for s in t.stages] == [("stage2", 400), ("stage2_tmax800", 800)]
    t.run()
    batches = _batches(out)
    first = [n for st, n in batches if st == "stage2"]
    second = [n for st, n in batches if st == "stage2_tmax800"]
    assert first and second
    assert all(400 <= n < 800 for n in first)  # at least T_max: the last step of all UAVs completes it
    assert all(n >= 800 for n in second)
    assert sum(first) + sum(second) == int(read_checkpoint(out / CHECKPOINT)["samples"]) >= 2400
    stages = read_checkpoint(out / CHECKPOINT)["config"]["stages"]
    assert [s["t_max"] for s in stages] == [400, 800]
    # a resume that goes on with the new T_max extends that stage; the old one is named when refused
    t2 = Trainer(_tiny(800, budget=3200), out)  # type: ignore[arg-type]
    t2.load(out / CHECKPOINT)
    assert [s.name for s in t2.stages] == ["stage2", "stage2_tmax800"]
    done = int(read_checkpoint(out / CHECKPOINT)["samples"])
    assert train_main(["ppo-nc", "--budget", str(done), "--envs", "2", "--out", str(out), "--resume",
                       "--quiet"]) == 2
    assert "--t-max 8000 differs from the run's 800" in capsys.readouterr().err


@pytest.mark.parametrize("t_max", [0, -8000])
def test_bad_t_max_is_refused_by_name(t_max: int, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(UserInputError, match=r"--t-max .*: expected at least 1 sample per iteration"):
        Trainer(_tiny(t_max), Path("/nonexistent/x"))  # type: ignore[arg-type]
    assert train_main(["ppo-nc", "--t-max", str(t_max), "--out", "/nonexistent/x"]) == 2
    assert f"--t-max {t_max}: expected at least 1 sample per iteration" in capsys.readouterr().err
