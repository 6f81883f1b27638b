"""The run's configuration (TrainConfig) and the trainer's constants: versions, file names, evaluation
caps."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

from cacda_bench.policies.network import ARCH_VERSION
from cacda_bench.train.ppo import Learner, PPOConfig
from cacda_bench.train.settings import (
    StageSettings,
)
from cacda_bench.train.sim2d import (
    Sim2DConfig,
)
from cacda_bench.train.trainer.curriculum import StagePlan, plan

# the learner's rules a run trains under (train/ppo.py): 1 scored the unclipped sample, checked KL per
# epoch with β unbounded and parked finished UAVs; 2 has Learner's options (defaults: the fixed rules),
# one critic pass per rollout step, π_old and V_old from the rollout, micro-batches, capped evaluations
# and parked UAVs out of everyone's neighbour observation; 3 adds the actor's fresh Adam moments at each
# update (Learner.actor_moments); 4 grows each update's first epoch of actor steps to lr_θ from fresh
# moments ("warmup"). A run resumes only under its own version (older ones by their migrations).
LEARNER_VERSION = 4
# the layout of checkpoint.pt and of policy files (their keys; the stages as flat StagePlan records): a
# change of layout increments it and adds one migration from the version before to `load`
CHECKPOINT_SCHEMA = 1
# a model-selection episode ends at EVAL_S_PER_M s per metre of the scene's longest leg + EVAL_SLACK_S
# (or the run's episode cap, if shorter): a UAV circling its goal no longer flies to the cap
EVAL_S_PER_M, EVAL_SLACK_S = 2.0, 10.0
CHECKPOINT = "checkpoint.pt"
METRICS = "metrics.jsonl"
SNAPSHOTS = "snapshots"  # every evaluated actor, when TrainConfig.snapshots


@dataclass(frozen=True)
class TrainConfig:
    method: str
    budget: int  # samples over all stages
    seed: int = 0
    n_envs: int = 8
    max_steps: int = 1000
    # every stage's settings (train/settings.py): of the stages of a new run; a resume with other ones ends
    # the current stage where it is and trains the rest of the budget in a new stage named by the changes
    stage: StageSettings = field(default_factory=StageSettings)
    # CRL's stage 1 flies Table 3's crossing scaled by U(lo, hi) at every reset (Sim2DConfig.scale;
    # ours, the paper trains at the fixed scale); fixed for a run
    stage1_scale: tuple[float, float] = (1.0, 1.0)
    threads: int = 1
    device: str = "cpu"
    checkpoint_every_s: float = 300.0
    checkpoint_every_iter: int = 0  # > 0: also every that many iterations (tests)
    collision_terminal: bool = True  # see Sim2DConfig.collision_terminal
    backend: str = "local"  # "ray": rollout workers as Ray actors, the learner here
    ray_workers: int = 2
    ray_address: str | None = None
    eval_every: int = 5  # iterations between model-selection evaluations on the training scene; 0: off
    snapshots: bool = False  # also keep every evaluated LiDAR actor in OUT/snapshots (train/select.py)
    # the new stage a resume with another setting starts goes on with the stage before's β and Adam
    # moments (StagePlan.carry; ours): only a resume can start such a stage
    carry_optimizer: bool = False
    ppo: PPOConfig = field(default_factory=PPOConfig)
    learner: Learner = field(default_factory=Learner)

    def to_json(self, stages: list[StagePlan] | None = None) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        stages = stages or plan(self.method, self.budget, self.stage, self.stage1_scale)
        d["stages"] = [dataclasses.asdict(s) for s in stages]
        d["arch_version"] = ARCH_VERSION
        d["learner_version"] = LEARNER_VERSION
        lag = Sim2DConfig()
        d["sim2d"] = {"tau_v": lag.tau_v, "tau_w": lag.tau_w, "dt": lag.dt,
                      "ring": dataclasses.asdict(lag.ring)}
        d["choices"] = {  # where the paper is silent (train/ppo.py, task/reward.py, policies/network.py)
            "delta_dn": "decrease of the neighbour distance, d_n(t-1) - d_n(t): approach is penalized",
            "xi_term": "subtracted (a penalty beyond 2 KL_target)",
            "minibatch": self.ppo.minibatch,
            "advantages": "normalized over the batch",
            "critic_target": "discounted reward-to-go, bootstrapped with V at time caps and batch ends",
            "sigma": self.stage.sigma,
            "obstacle_clearance_shaping_m": self.stage.clearance,
            "obstacle_proximity_penalty": {"per_step_at_contact": self.stage.proximity[0],
                                           "range_m": self.stage.proximity[1]},
            "episode_cap_steps": self.max_steps,
            "input_scale": "goal / 10 m, neighbour / 5 m, velocity as is",
            "model_selection": (f"every {self.eval_every} iterations, the actor is evaluated on the "
                                "stage's own training scene (one episode per UAV with the mean action, "
                                "two with sampled actions); the best score (arrivals minus collisions, "
                                "later wins ties) of the stage is shipped, and CRL's stage 2 starts from "
                                "stage 1's best. Scenes 1-3 are never used in training or selection."),
        }
        return d
