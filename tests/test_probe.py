"""train/probe.py's resumed copy (the measurements of experiments/train/grad_noise.py and critic_fit.py,
whose tests resume real runs with it): a folder without a run's checkpoint is refused naming the folder
and the file, and nothing is written there."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from cacda_bench.errors import UserInputError
from cacda_bench.train.probe import resumed_copy


def test_a_folder_without_a_checkpoint_is_refused_by_name(tmp_path: Path) -> None:
    run = tmp_path / "not-a-run"
    run.mkdir()
    with pytest.raises(UserInputError, match=re.escape(f"{run}: no checkpoint.pt")), \
            resumed_copy(run, ["ppo-nc"]):
        pass
    assert not any(run.iterdir())
