"""GAE's lambda as a stage setting (`python -m cacda_bench.train METHOD --gae-lambda L`, Table 2: 0.95):
a resume with another L ends the stage where it is and trains the rest of the budget as a new stage
"<stage>_lamL" whose rollouts estimate advantages with L; a lambda outside [0, 1] is refused by name."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cacda_bench.errors import UserInputError
from cacda_bench.policies.files import read_checkpoint
from cacda_bench.train.__main__ import main as train_main
from cacda_bench.train.ppo import gae
from cacda_bench.train.rollout import Collector
from cacda_bench.train.trainer import CHECKPOINT, Trainer
from tests.tiny import tiny_config


def _tiny(lam: float, budget: int = 800) -> Any:
    return tiny_config(budget=budget, lam=lam)


def test_resume_with_another_lambda_trains_the_rest_as_a_new_stage_with_it(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "run"
    Trainer(_tiny(0.95), out).run()
    t = Trainer(_tiny(0.5, budget=1600), out)
    t.load(out / CHECKPOINT)
    assert [(s.name, s.lam) for s in t.stages] == [("stage2", 0.95), ("stage2_lam0.5", 0.5)]
    seen: list[float] = []
    collect = Collector.collect

    def spy(self: Collector, model: Any, n: int, gamma: float, lam: float) -> Any:
        seen.append(lam)
        return collect(self, model, n, gamma, lam)

    monkeypatch.setattr(Collector, "collect", spy)
    t.run()
    assert seen and set(seen) == {0.5}  # every rollout of the new stage, not the run's first lambda
    stages = read_checkpoint(out / CHECKPOINT)["config"]["stages"]
    assert [(s["name"], s["lam"]) for s in stages] == [("stage2", 0.95), ("stage2_lam0.5", 0.5)]
    done = int(read_checkpoint(out / CHECKPOINT)["samples"])
    assert train_main(["ppo-nc", "--budget", str(done), "--envs", "2", "--t-max", "400", "--out", str(out),
                       "--resume", "--quiet"]) == 2
    assert "--gae-lambda 0.95 differs from the run's 0.5" in capsys.readouterr().err


def test_lambda_zero_is_the_one_step_td_error_and_one_the_return_minus_value() -> None:
    rng = np.random.default_rng(0)
    r, v = rng.normal(size=(2, 6, 4))
    nv = np.concatenate([v[1:], rng.normal(size=(1, 4))])  # V(s_t+1) of the same segment
    term = np.zeros((6, 4), dtype=bool)
    cut = np.zeros((6, 4), dtype=bool)
    cut[-1] = True  # the batch ends: bootstrap with V of the next state
    adv0, ret = gae(r, v, nv, term, cut, gamma=0.9, lam=0.0)
    assert np.allclose(adv0, r + 0.9 * nv - v)
    adv1, _ = gae(r, v, nv, term, cut, gamma=0.9, lam=1.0)
    assert np.allclose(adv1, ret - v)  # the critic's target (reward-to-go) less its value


@pytest.mark.parametrize("lam", [-0.1, 1.5, float("nan")])
def test_bad_lambda_is_refused_by_name(lam: float, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(UserInputError, match=r"--gae-lambda .*: expected a GAE lambda in \[0, 1\]"):
        Trainer(_tiny(lam), Path("/nonexistent/x"))
    assert train_main(["ppo-nc", "--gae-lambda", str(lam), "--out", "/nonexistent/x"]) == 2
    assert f"--gae-lambda {lam}: expected a GAE lambda in [0, 1]" in capsys.readouterr().err
