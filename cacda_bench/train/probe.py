"""A run's trainer resumed from a temporary copy of its checkpoint, for measurements that must not touch
the run (experiments/train/grad_noise.py, critic_fit.py): with the run's own trainer options it is at the
run's iteration, stage and generators, so that its next rollouts are the batches the run would collect."""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from cacda_bench.errors import UserInputError
from cacda_bench.policies.files import read_checkpoint
from cacda_bench.train.__main__ import parser, train_config
from cacda_bench.train.trainer import CHECKPOINT, Trainer


@contextmanager
def resumed_copy(run: Path, trainer_args: list[str]) -> Iterator[tuple[Trainer, dict[str, Any]]]:
    """(the trainer, the run's checkpoint) for RUN resumed with `trainer_args` (the run's options, as
    after `python -m cacda_bench.train`); options that would start a new stage are refused by name."""
    if not (run / CHECKPOINT).is_file():
        raise UserInputError(f"{run}: no {CHECKPOINT}")
    ck = read_checkpoint(run / CHECKPOINT)
    with tempfile.TemporaryDirectory() as tmp:
        for f in (CHECKPOINT, "policy.pt"):  # the checkpoint keeps its selected actor in policy.pt
            if (run / f).is_file():
                shutil.copy(run / f, Path(tmp) / f)
        targs = parser().parse_args([*trainer_args, "--budget", str(int(ck["config"]["budget"])),
                                     "--out", tmp, "--resume", "--quiet"])
        t = Trainer(train_config(targs), Path(tmp))
        t.load(Path(tmp) / CHECKPOINT)
        if len(t.stages) != len(ck["config"]["stages"]):
            own = ck["config"]["stages"][int(ck["stage_idx"])]["name"]
            raise UserInputError(f"the trainer options make a new stage {t.stages[-1].name}: pass the "
                                 f"run's own options (its stage is {own})")
        yield t, ck
