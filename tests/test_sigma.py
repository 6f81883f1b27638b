"""The exploration noise (`python -m cacda_bench.train METHOD --sigma S`): the paper's fixed "set sigma"
(0.3 by default) is the spread of the sampled actions about the actor's mean (a resume with another S trains
the rest as a new stage sampling with S: the table of test_stage_settings.py); stages recorded before the
option read as 0.3; a sigma outside (0, 1] is refused by name."""

from __future__ import annotations

from pathlib import Path

import pytest
import torch

from cacda_bench.errors import UserInputError
from cacda_bench.train.__main__ import main as train_main
from cacda_bench.train.trainer import StagePlan, Trainer
from tests.tiny import tiny_config


@torch.no_grad()
def _spread(t: Trainer) -> float:
    """The standard deviation of one rollout's sampled actions about the actor's mean."""
    batch, _ = t.rollout()
    mean = t.model.mean(batch.lidar, batch.low)
    return float((batch.action - mean).std())


def test_the_rollouts_spread_by_sigma(tmp_path: Path) -> None:
    for sigma in (0.3, 0.1):
        t = Trainer(tiny_config(sigma=sigma), tmp_path / f"s{sigma}")
        assert t.model.sigma == sigma
        assert _spread(t) == pytest.approx(sigma, rel=0.1)


def test_stages_recorded_before_the_option_read_as_0_3() -> None:
    recorded = {"name": "stage2", "scene": "stage2", "lidar": True, "comm": True, "budget": 10}
    assert StagePlan(**recorded).sigma == 0.3  # type: ignore[arg-type]


@pytest.mark.parametrize("sigma", [0.0, -0.1, 1.5, float("nan")])
def test_bad_sigma_is_refused_by_name(sigma: float, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(UserInputError, match=r"--sigma .*: expected a standard deviation in \(0, 1\]"):
        Trainer(tiny_config(sigma=sigma), Path("/nonexistent/x"))
    assert train_main(["ppo-nc", "--sigma", str(sigma), "--out", "/nonexistent/x"]) == 2
    assert f"--sigma {sigma}: expected a standard deviation" in capsys.readouterr().err
