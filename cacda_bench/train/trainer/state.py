"""The state the trainer's parts share (TrainerState), declared for the type checker."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from cacda_bench.policies.network import ActorCritic
from cacda_bench.train.rollout import Collector
from cacda_bench.train.sim2d import (
    Sim2D,
)
from cacda_bench.train.trainer.config import TrainConfig
from cacda_bench.train.trainer.curriculum import StagePlan


class TrainerState:
    """What the trainer's parts share (Trainer sets it): the run, its stages and progress, the model and
    its optimizers, the collectors and the random streams."""

    cfg: TrainConfig
    out: Path
    stages: list[StagePlan]
    stage_idx: int
    iteration: int
    samples: int
    stage_samples: int
    beta: float
    best: dict[str, Any] | None
    model: ActorCritic
    opt_pi: torch.optim.Adam
    opt_v: torch.optim.Adam
    sim: Sim2D
    collectors: list[Collector]
    workers: list[Any]
    gen: torch.Generator
    rng: np.random.Generator
    _episode_count: int
    _stop: bool

    def _build_stage(self, fresh_model: bool, fresh_optimizers: bool = True) -> None:
        raise NotImplementedError

    def _set_critic_lr(self) -> None:
        raise NotImplementedError

    def _episodes(self) -> int:
        raise NotImplementedError

    def _save_policy(self, name: str, actor: dict[str, torch.Tensor] | None = None,
                     selected: dict[str, Any] | None = None) -> None:
        raise NotImplementedError
