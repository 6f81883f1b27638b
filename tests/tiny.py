"""A tiny PPO-NC training configuration for the tests of stage-changing options (two environments of
40-step episodes, 400 samples per iteration, one epoch each)."""

from __future__ import annotations

import dataclasses

from cacda_bench.train.ppo import PPOConfig
from cacda_bench.train.trainer import TrainConfig


def tiny_config(**kw: object) -> TrainConfig:
    base = TrainConfig(method="ppo-nc", budget=800, n_envs=2, checkpoint_every_iter=1, eval_every=0,
                       max_steps=40, ppo=PPOConfig(t_max=400, epochs_pi=1, epochs_v=1))
    return dataclasses.replace(base, **kw)  # type: ignore[arg-type]
