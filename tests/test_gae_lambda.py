"""GAE's lambda as a stage setting (`python -m cacda_bench.train METHOD --gae-lambda L`, Table 2: 0.95):
lambda 0 is the one-step TD error and 1 the return minus the value (a resume with another L trains the rest
as a new stage whose rollouts use L: the table of test_stage_settings.py); a lambda outside [0, 1] is
refused by name."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from cacda_bench.errors import UserInputError
from cacda_bench.train.__main__ import main as train_main
from cacda_bench.train.ppo import gae
from cacda_bench.train.trainer import Trainer
from tests.tiny import tiny_config


def _tiny(lam: float, budget: int = 800) -> Any:
    return tiny_config(budget=budget, lam=lam)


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
