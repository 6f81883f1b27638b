"""The training loop: rollouts in `Sim2D`, Algorithm 1 updates, metrics, atomic checkpoints,
exact resume, and the two-stage curriculum.

Methods (equal budgets, counted in agent-steps = samples):
- `cacda-crl`: stage 1 (partial network, scene stage1, no LiDAR) for half the budget, then the
  expanded full network in stage2 for the other half;
- `cacda-drl`: the full network in stage2 for the whole budget;
- `ppo-nc`: the full network in stage2 without communication (the neighbour input reads 0).

Ours, off by default (the paper's curriculum without them): CRL's stage 1 may fly its crossing at
random scales (`stage1_scale`), and its stage 2 may keep some of its environments in that crossing
(`stage2_rehearsal` of `n_envs`, with LiDAR), each scene's share of every batch in proportion to its
environments, and model selection scoring both scenes equally (stage 2 on the obstacle field alone
lost stage 1's UAV-UAV avoidance in every run without it: experiments/transfer_gap/
stage1_on_bench.md; experiments/curriculum/).
"""

from cacda_bench.train.settings import SIGMA, check_lam, check_lr, check_sigma
from cacda_bench.train.trainer.config import (
    CHECKPOINT,
    CHECKPOINT_SCHEMA,
    EVAL_S_PER_M,
    EVAL_SLACK_S,
    LEARNER_VERSION,
    METRICS,
    SNAPSHOTS,
    TrainConfig,
)
from cacda_bench.train.trainer.curriculum import (
    METHODS,
    ROTATED_EVALS,
    StagePlan,
    mean_action_envs,
    plan,
    sim_config,
    stage_record,
)
from cacda_bench.train.trainer.loop import Trainer
from cacda_bench.train.trainer.selection import evaluate_policy, mean_actions

__all__ = [
    "CHECKPOINT", "CHECKPOINT_SCHEMA", "EVAL_SLACK_S", "EVAL_S_PER_M", "LEARNER_VERSION", "METHODS",
    "METRICS", "ROTATED_EVALS", "SIGMA", "SNAPSHOTS", "StagePlan", "TrainConfig", "Trainer", "check_lam",
    "check_lr", "check_sigma", "evaluate_policy", "mean_action_envs", "mean_actions", "plan", "sim_config",
    "stage_record",
]
