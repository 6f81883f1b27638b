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

from __future__ import annotations

import dataclasses
import json
import logging
import math
import signal
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numba
import numpy as np
import torch

from cacda_bench.errors import UserInputError
from cacda_bench.model.scene import load_scene
from cacda_bench.policies.files import SELECTED, read_checkpoint, write_compressed
from cacda_bench.policies.network import ARCH_VERSION, ActorCritic, expand_partial
from cacda_bench.task.layout import FIXED_LAYOUT, Layout
from cacda_bench.task.observation import check_comm_range, check_goal_floor
from cacda_bench.task.reward import RewardConfig, check_clearance, check_proximity
from cacda_bench.train.ppo import Batch, Learner, PPOConfig, update
from cacda_bench.train.rollout import Collector, merge, start_workers
from cacda_bench.train.sim2d import (
    ABSENT,
    ACTIVE,
    ARRIVED,
    COLLIDED,
    Sim2D,
    Sim2DConfig,
    check_goal_obstacles,
    check_goal_starts,
    check_moving,
    check_scatter,
    check_shift,
    check_uavs,
)

log = logging.getLogger(__name__)
METHODS = ("cacda-crl", "cacda-drl", "ppo-nc")
# the learner's rules a run trains under (train/ppo.py): 1 scored the unclipped sample, checked KL per
# epoch with β unbounded and parked finished UAVs; 2 has Learner's options (defaults: the fixed rules),
# one critic pass per rollout step, π_old and V_old from the rollout, micro-batches, capped evaluations
# and parked UAVs out of everyone's neighbour observation. A run resumes only under its own version.
LEARNER_VERSION = 2
# the layout of checkpoint.pt and of policy files (their keys; the stages as flat StagePlan records): a
# change of layout increments it and adds one migration from the version before to `load`
CHECKPOINT_SCHEMA = 1
# a model-selection episode ends at EVAL_S_PER_M s per metre of the scene's longest leg + EVAL_SLACK_S
# (or the run's episode cap, if shorter): a UAV circling its goal no longer flies to the cap
EVAL_S_PER_M, EVAL_SLACK_S = 2.0, 10.0
CHECKPOINT = "checkpoint.pt"
METRICS = "metrics.jsonl"
SNAPSHOTS = "snapshots"  # every evaluated actor, when TrainConfig.snapshots
ROTATED_EVALS = 4  # mean-action episodes per model-selection evaluation of a stage with a moved layout
# the exploration noise's standard deviation (the paper's fixed "set sigma"; training_notes.md measured
# 0.3 as workable for actions in [0, 1] m/s and [-1, 1] rad/s); every older stage flew it
SIGMA = 0.3


def check_sigma(sigma: float, name: str) -> None:
    """An exploration noise's domain; `name` as the caller's user wrote it."""
    if not (math.isfinite(sigma) and 0.0 < sigma <= 1.0):
        raise UserInputError(f"{name} {sigma}: expected a standard deviation in (0, 1] "
                             "(the actions are speeds of at most 1 m/s and 1 rad/s)")


def check_lr(lr: float, name: str) -> None:
    """An Adam step size (`name` its flag in the message): finite and positive."""
    if not (math.isfinite(lr) and lr > 0.0):  # also refuses NaN
        raise UserInputError(f"{name} {lr}: expected an Adam step size > 0")


def check_lam(lam: float, name: str) -> None:
    """A GAE lambda (`name` its flag in the message): in [0, 1]."""
    if not (math.isfinite(lam) and 0.0 <= lam <= 1.0):
        raise UserInputError(f"{name} {lam}: expected a GAE lambda in [0, 1]")


def mean_action_envs(layout: Layout, uavs: tuple[int, int] | None = None) -> int:
    """Mean-action episodes of a model-selection evaluation: one in a fixed layout with every UAV;
    ROTATED_EVALS where the layout is turned or shifted or the obstacle field redrawn or crossed by
    random movers, or where each episode flies its own subset of the UAVs (`uavs`; the same draws,
    from the evaluation's fixed seed, every time)."""
    return ROTATED_EVALS if layout.moved or uavs is not None else 1


@dataclass(frozen=True)
class StagePlan:
    name: str  # "stage1" | "stage2"
    scene: str
    lidar: bool
    comm: bool
    budget: int  # samples
    motion: str = "unicycle"  # Sim2DConfig.motion (stages recorded before it existed: the unicycle)
    visibility: str = "full"  # Sim2DConfig.visibility (older stage records: full)
    scale: tuple[float, float] = (1.0, 1.0)  # Sim2DConfig.scale (older stage records: 1)
    # ours: this many of the run's environments fly stage 1's crossing (scaled by `rehearsal_scale`)
    # instead of `scene`, so that a later stage keeps what stage 1 taught (0: none, as the paper)
    rehearsal: int = 0
    rehearsal_scale: tuple[float, float] = (1.0, 1.0)
    # Sim2DConfig.uavs of the rehearsed crossing (ours; None: all 12, as older stages)
    rehearsal_uavs: tuple[int, int] | None = None
    rotate: bool = False  # Sim2DConfig.rotate of `scene` (ours; older stage records: no)
    shift: float = 0.0  # Sim2DConfig.shift of `scene`, m (ours; older stage records: 0)
    # Sim2DConfig.random_obstacles of `scene` (ours; older stage records: the fixed field)
    random_obstacles: bool = False
    # Sim2DConfig.moving_obstacles of `scene` (ours; older stage records: none)
    moving_obstacles: int = 0
    # Sim2DConfig.goal_obstacles of `scene` (ours; older stage records: none)
    goal_obstacles: int = 0
    # Sim2DConfig.scatter_obstacles of `scene` (ours; older stage records: no)
    scatter_obstacles: bool = False
    # Sim2DConfig.goal_starts of `scene` (ours; older stage records: none)
    goal_starts: float = 0.0
    sigma: float = SIGMA  # the stage's exploration noise (older stage records: SIGMA)
    # RewardConfig.d_c of the stage, m: the obstacle clearance shaping's range (ours; 0: off, the paper's
    # reward, as every older stage record)
    clearance: float = 0.0
    # RewardConfig.(k_p, d_p) of the stage: the obstacle proximity penalty per step at contact and its
    # range, m (ours; k_p 0: off, the paper's reward, as every older stage record)
    proximity: tuple[float, float] = (0.0, 0.0)
    # samples per iteration, T_max of Algorithm 1 (Table 2: 8000; older stage records read
    # as the run's recorded --t-max)
    t_max: int = 8000
    # GAE's lambda of the stage's advantages (Table 2: 0.95; ours to change, older stage
    # records read as the run's recorded ppo.lam)
    lam: float = 0.95
    # Adam's step size of the stage's critic fit, lr_φ (Table 2: 1e-3; ours to change, older stage
    # records read as the run's recorded ppo.lr_v)
    lr_v: float = 1e-3
    # the stage begins with the stage before's KL coefficient β and Adam moments (ours, a stage that a
    # resume with --carry-optimizer starts); else with Table 2's β0 and fresh moments, as every older
    # stage record
    carry: bool = False
    # Sim2DConfig.comm_range of every scene of the stage, m (ours; None: unlimited, the paper's, as every
    # older stage record)
    comm_range: float | None = None
    # Sim2DConfig.goal_floor of every scene of the stage, m (ours; 0: the goal as it is, the paper's, as
    # every older stage record)
    goal_floor: float = 0.0

    @property
    def layout(self) -> Layout:
        return Layout(self.rotate, self.shift, self.random_obstacles, self.moving_obstacles,
                      self.goal_obstacles, self.scatter_obstacles, self.goal_starts)


def plan(method: str, budget: int, motion: str = "unicycle", visibility: str = "full",
         stage1_scale: tuple[float, float] = (1.0, 1.0), stage2_rehearsal: int = 0,
         layout: Layout = FIXED_LAYOUT,
         rehearsal_scale: tuple[float, float] | None = None,
         rehearsal_uavs: tuple[int, int] | None = None, sigma: float = SIGMA,
         clearance: float = 0.0, proximity: tuple[float, float] = (0.0, 0.0),
         t_max: int = 8000, lam: float = 0.95, lr_v: float = 1e-3,
         comm_range: float | None = None, goal_floor: float = 0.0) -> list[StagePlan]:
    """The stages of a new run; `layout` applies to the obstacle-field stage (stage 2), whose rehearsed
    crossing is scaled by `rehearsal_scale` (None: as stage 1's) and flown by `rehearsal_uavs` of its
    UAVs (None: all); every stage explores with `sigma`, rewards with the obstacle `clearance`
    shaping (0: off) and `proximity` penalty (K, D; K 0: off), collects `t_max` samples per iteration,
    estimates advantages with GAE's `lam`, fits the critic with Adam's step `lr_v` and observes the
    nearest neighbour within `comm_range` (None: at any distance) and each goal at least `goal_floor`
    m away (0: as it is)."""
    prox = _prox(proximity)
    moved = {**layout.fields(), "sigma": sigma, "clearance": clearance, "proximity": prox, "t_max": t_max,
             "lam": lam, "lr_v": lr_v, "comm_range": comm_range,
             "goal_floor": goal_floor}
    if method == "cacda-crl":
        half = budget // 2
        scale = (float(stage1_scale[0]), float(stage1_scale[1]))
        return [StagePlan("stage1", "stage1", False, True, half, motion, visibility, scale, sigma=sigma,
                          clearance=clearance, proximity=prox, t_max=t_max, lam=lam, lr_v=lr_v,
                          comm_range=comm_range, goal_floor=goal_floor),
                StagePlan("stage2", "stage2", True, True, budget - half, motion, visibility,
                          rehearsal=stage2_rehearsal,
                          rehearsal_scale=_rehearsal_scale(stage2_rehearsal, rehearsal_scale, scale),
                          rehearsal_uavs=rehearsal_uavs if stage2_rehearsal else None, **moved)]
    if method == "cacda-drl":
        return [StagePlan("stage2", "stage2", True, True, budget, motion, visibility, **moved)]
    if method == "ppo-nc":
        return [StagePlan("stage2", "stage2", True, False, budget, motion, visibility, **moved)]
    raise UserInputError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")


def _prox(p: tuple[float, float]) -> tuple[float, float]:
    """A proximity setting as compared and recorded: off is (0, 0) whatever its range."""
    return (0.0, 0.0) if float(p[0]) == 0.0 else (float(p[0]), float(p[1]))


class Rehearsal(NamedTuple):
    """A stage's rehearsal of stage 1's crossing: environments, scale and UAVs (as flags in messages)."""

    n: int
    scale: tuple[float, float]
    uavs: tuple[int, int] | None = None

    def __str__(self) -> str:
        if not self.n:
            return "0"
        u = f", {self.uavs[0]}-{self.uavs[1]} UAVs" if self.uavs is not None else ""
        return f"{self.n} (scale {self.scale[0]:g}-{self.scale[1]:g}{u})"

    def name(self) -> str:
        """Its part of a new stage's name."""
        if not self.n:
            return "norehearse"
        return f"rehearse{self.n}" + (f"u{self.uavs[0]}-{self.uavs[1]}" if self.uavs is not None else "")


def _rehearsal_scale(rehearsal: int, requested: tuple[float, float] | None,
                     stage1_scale: tuple[float, float]) -> tuple[float, float]:
    if not rehearsal:
        return (1.0, 1.0)
    lo, hi = requested if requested is not None else stage1_scale
    return (float(lo), float(hi))


@dataclass(frozen=True)
class TrainConfig:
    method: str
    budget: int  # samples over all stages
    seed: int = 0
    n_envs: int = 8
    max_steps: int = 1000
    # the exploration noise (SIGMA); a resume with another value ends the current stage where it is and
    # trains the rest of the budget in a new stage "<stage>_sigmaS" (ours: the paper keeps one sigma)
    sigma: float = SIGMA
    # RewardConfig.d_c, m: eq. 9's shaping for the nearest obstacle within this range (ours; 0: off, the
    # paper's reward); a resume with another value trains the rest in a new stage "<stage>_clearD"
    clearance: float = 0.0
    # RewardConfig.(k_p, d_p): a penalty per step near obstacles, K at contact falling to 0 at D m (ours;
    # K 0: off, the paper's reward); a resume with another value trains the rest in "<stage>_proxK-D"
    proximity: tuple[float, float] = (0.0, 0.0)
    threads: int = 1
    device: str = "cpu"
    checkpoint_every_s: float = 300.0
    checkpoint_every_iter: int = 0  # > 0: also every that many iterations (tests)
    collision_terminal: bool = True  # see Sim2DConfig.collision_terminal
    # see Sim2DConfig.motion / .visibility: of every stage of a new run; resuming with another motion
    # or visibility model ends the current stage where it is and trains the rest of the budget in a
    # new stage with these
    motion: str = "unicycle"
    visibility: str = "full"
    # CRL's stage 1 flies Table 3's crossing scaled by U(lo, hi) at every reset (Sim2DConfig.scale;
    # ours, the paper trains at the fixed scale); fixed for a run
    stage1_scale: tuple[float, float] = (1.0, 1.0)
    # CRL's stage 2 flies this many of its n_envs environments in stage 1's (scaled) crossing, with
    # LiDAR (StagePlan.rehearsal; ours, the paper's stage 2 is the obstacle field only), that crossing
    # scaled by U(lo, hi) of `rehearsal_scale` (None: as stage 1's); resuming with another rehearsal
    # ends the current stage where it is and trains the rest of the budget in a new stage "_rehearseN"
    stage2_rehearsal: int = 0
    rehearsal_scale: tuple[float, float] | None = None
    # the rehearsed crossing keeps LO..HI of its 12 UAVs at every reset (Sim2DConfig.uavs; ours, None:
    # all); a resume with another value starts a new stage as a rehearsal change does
    rehearsal_uavs: tuple[int, int] | None = None
    # stage 2's obstacle field turned by a random angle at every reset (Sim2DConfig.rotate; ours, the
    # paper trains in the fixed layout); resuming with another value ends the current stage where it
    # is and trains the rest of the budget in a new stage "<stage>_rotate" (or "_fixed")
    rotate_layout: bool = False
    # stage 2's starts and goals moved by a random vector within this radius (m) at every reset
    # (Sim2DConfig.shift; ours); a resume with another value starts a new stage "<stage>_shiftD"
    layout_shift: float = 0.0
    # stage 2's obstacles left out or given new random shapes and jittered places at every reset
    # (Sim2DConfig.random_obstacles; ours); a resume with another value starts a new stage "<stage>_randobst"
    random_obstacles: bool = False
    # stage 2's field crossed by this many random moving discs, drawn at every reset (Sim2DConfig.
    # moving_obstacles; ours); a resume with another value starts a new stage "<stage>_movingK"
    moving_obstacles: int = 0
    # stage 2's random fields given this many more random obstacles near the goals at every reset
    # (Sim2DConfig.goal_obstacles; ours); a resume with another value starts a new stage "<stage>_goalK"
    goal_obstacles: int = 0
    # stage 2's random fields' obstacles placed uniformly over the disc the UAVs cross at every reset
    # (Sim2DConfig.scatter_obstacles; ours); a resume with another value starts a new stage "<stage>_scatter"
    scatter_obstacles: bool = False
    # stage 2's UAVs each started, with this probability, 1-5 m from their goals at a random bearing and
    # heading at every reset (Sim2DConfig.goal_starts; ours); a resume with another value starts a new
    # stage "<stage>_gstartP"
    goal_starts: float = 0.0
    # every stage's neighbour observation saturates at this range, m (Sim2DConfig.comm_range; ours, None:
    # unlimited, as the paper); a resume with another value starts a new stage "<stage>_commR"
    comm_range: float | None = None
    # every stage's goal observation is floored at this distance, m (Sim2DConfig.goal_floor; ours, 0: off,
    # as the paper); a resume with another value starts a new stage "<stage>_gfloorF"
    goal_floor: float = 0.0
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

    @property
    def layout(self) -> Layout:
        """Stage 2's layout options as one value (the fields above, named as their flags)."""
        return Layout(self.rotate_layout, self.layout_shift, self.random_obstacles, self.moving_obstacles,
                      self.goal_obstacles, self.scatter_obstacles, self.goal_starts)

    def to_json(self, stages: list[StagePlan] | None = None) -> dict[str, Any]:
        d = dataclasses.asdict(self)
        stages = stages or plan(self.method, self.budget, self.motion, self.visibility, self.stage1_scale,
                                 self.stage2_rehearsal, self.layout, self.rehearsal_scale,
                                 self.rehearsal_uavs, self.sigma, self.clearance, self.proximity,
                                 self.ppo.t_max, self.ppo.lam, self.ppo.lr_v, self.comm_range,
                                 self.goal_floor)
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
            "sigma": self.sigma,
            "obstacle_clearance_shaping_m": self.clearance,
            "obstacle_proximity_penalty": {"per_step_at_contact": self.proximity[0],
                                           "range_m": self.proximity[1]},
            "episode_cap_steps": self.max_steps,
            "input_scale": "goal / 10 m, neighbour / 5 m, velocity as is",
            "model_selection": (f"every {self.eval_every} iterations, the actor is evaluated on the "
                                "stage's own training scene (one episode per UAV with the mean action, "
                                "two with sampled actions); the best score (arrivals minus collisions, "
                                "later wins ties) of the stage is shipped, and CRL's stage 2 starts from "
                                "stage 1's best. Scenes 1-3 are never used in training or selection."),
        }
        return d


class Trainer:
    def __init__(self, cfg: TrainConfig, out: Path):
        self.cfg = cfg
        self.out = out
        lo, hi = cfg.stage1_scale
        if not 0.0 < lo <= hi:
            raise UserInputError(f"--stage1-scale {lo} {hi}: expected 0 < LO <= HI")
        if (lo, hi) != (1.0, 1.0) and cfg.method != "cacda-crl":
            raise UserInputError(f"--stage1-scale: {cfg.method} has no stage 1 (only cacda-crl has)")
        r = cfg.stage2_rehearsal
        if r and cfg.method != "cacda-crl":
            raise UserInputError(f"--stage2-rehearsal: {cfg.method} has no stage 1 to rehearse "
                                 "(only cacda-crl has)")
        if not 0 <= r < cfg.n_envs:
            raise UserInputError(f"--stage2-rehearsal {r}: expected 0 <= N < --envs ({cfg.n_envs}), so that "
                                 "some environments fly stage 2's own scene")
        if r and cfg.backend == "ray":
            raise UserInputError("--stage2-rehearsal runs with the local backend only, not --backend ray")
        if cfg.rehearsal_scale is not None:
            rlo, rhi = cfg.rehearsal_scale
            if not r:
                raise UserInputError("--rehearsal-scale: only with --stage2-rehearsal N > 0")
            if not 0.0 < rlo <= rhi:
                raise UserInputError(f"--rehearsal-scale {rlo} {rhi}: expected 0 < LO <= HI")
        if cfg.rehearsal_uavs is not None:
            if not r:
                raise UserInputError("--rehearsal-uavs: only with --stage2-rehearsal N > 0")
            check_uavs(cfg.rehearsal_uavs, load_scene("stage1").n_uavs, "--rehearsal-uavs")
        check_shift(cfg.layout_shift, "--shift-layout")  # before stage 2 is built, by its flag
        check_moving(cfg.moving_obstacles, "--moving-obstacles")
        check_goal_obstacles(cfg.goal_obstacles, cfg.random_obstacles, "--goal-obstacles")
        check_scatter(cfg.scatter_obstacles, cfg.random_obstacles, "--scatter-obstacles")
        check_goal_starts(cfg.goal_starts, "--goal-starts")
        check_comm_range(cfg.comm_range, "--comm-range")
        check_goal_floor(cfg.goal_floor, "--goal-floor")
        check_sigma(cfg.sigma, "--sigma")
        check_clearance(cfg.clearance, RewardConfig().R_s, "--clearance")
        check_proximity(*cfg.proximity, RewardConfig().R_s, "--proximity")
        if not cfg.ppo.t_max >= 1:
            raise UserInputError(f"--t-max {cfg.ppo.t_max}: expected at least 1 sample per iteration")
        check_lam(cfg.ppo.lam, "--gae-lambda")
        check_lr(cfg.ppo.lr_v, "--critic-lr")
        self.stages = plan(cfg.method, cfg.budget, cfg.motion, cfg.visibility, cfg.stage1_scale, r,
                           cfg.layout, cfg.rehearsal_scale, cfg.rehearsal_uavs, cfg.sigma, cfg.clearance,
                           cfg.proximity, cfg.ppo.t_max, cfg.ppo.lam, cfg.ppo.lr_v, cfg.comm_range,
                           cfg.goal_floor)
        torch.set_num_threads(cfg.threads)
        # the 2-D simulator's parallel loops must not compete with torch's threads
        numba.set_num_threads(max(1, min(cfg.threads, numba.config.NUMBA_NUM_THREADS)))  # type: ignore[attr-defined]
        self.gen = torch.Generator().manual_seed(cfg.seed)
        self.rng = np.random.default_rng(cfg.seed)
        torch.manual_seed(cfg.seed)
        self.stage_idx = 0
        self.iteration = 0
        self.samples = 0  # over all stages
        self.stage_samples = 0
        self.beta = cfg.ppo.beta0
        self._episode_count = 0  # UAV episodes finished in earlier stages
        self.best: dict[str, Any] | None = None  # the stage's best evaluated actor (model selection)
        self._build_stage(fresh_model=True)
        self._stop = False

    # ------------------------------------------------------------------------- setup
    def _build_stage(self, fresh_model: bool, fresh_optimizers: bool = True) -> None:
        st = self.stages[self.stage_idx]
        sim_cfg = Sim2DConfig(scene=st.scene, n_envs=self.cfg.n_envs - st.rehearsal,
                              max_steps=self.cfg.max_steps,
                              lidar=st.lidar, comm=st.comm, comm_range=st.comm_range,
                              goal_floor=st.goal_floor,
                              collision_terminal=self.cfg.collision_terminal,
                              motion=st.motion, visibility=st.visibility, seed=self.cfg.seed,
                              scale=st.scale,
                              reward=RewardConfig(d_c=st.clearance, k_p=st.proximity[0], d_p=st.proximity[1]),
                              respawn=self.cfg.learner.fields == "dense", **st.layout.fields())
        self.sim = Sim2D(sim_cfg)
        self.collectors = [Collector(self.sim, self.gen)]
        if st.rehearsal:  # its own noise and scale streams (seed + 1)
            self.collectors.append(Collector(Sim2D(dataclasses.replace(
                sim_cfg, scene="stage1", n_envs=st.rehearsal, scale=st.rehearsal_scale,
                uavs=st.rehearsal_uavs, seed=self.cfg.seed + 1, **FIXED_LAYOUT.fields())), self.gen))
        self.workers = start_workers(self.cfg, sim_cfg) if self.cfg.backend == "ray" else []
        if fresh_model:
            self.model = ActorCritic(lidar=st.lidar).to(self.cfg.device)
        self.model.sigma = st.sigma  # a new stage may explore with another sigma than the one before
        if fresh_optimizers:
            self.opt_pi = torch.optim.Adam(self.model.actor.parameters(), lr=self.cfg.ppo.lr_pi)
            self.opt_v = torch.optim.Adam(self.model.critic.parameters(), lr=st.lr_v)
        self._set_critic_lr()

    def _set_critic_lr(self) -> None:
        """The stage's critic step size (also over moments carried or loaded with another)."""
        for g in self.opt_v.param_groups:
            g["lr"] = self.stages[self.stage_idx].lr_v

    def _next_stage(self) -> None:
        self._episode_count = self._episodes()
        partial = self.model
        # stage 1 peaks, then drifts: the full network goes on from its best evaluation; a stage that
        # changes only the motion or visibility model goes on from the current actor and critic
        if self.best is not None and not partial.has_lidar:
            partial.actor.load_state_dict(self.best["actor"])
            if "critic" in self.best:
                partial.critic.load_state_dict(self.best["critic"])
        self.best = None
        self.stage_idx += 1
        self.stage_samples = 0
        # the same network (no expansion) may go on with its β and Adam moments (StagePlan.carry)
        carry = self.stages[self.stage_idx].carry and partial.has_lidar
        if not carry:
            self.beta = self.cfg.ppo.beta0
        self.model = expand_partial(partial).to(self.cfg.device) if not partial.has_lidar else partial
        self._build_stage(fresh_model=False, fresh_optimizers=not carry)

    # ------------------------------------------------------------------------ rollouts
    def rollout(self) -> tuple[Batch, dict[str, float]]:
        """Collect >= T_max samples (the stage's): locally, or split over the Ray workers' environments."""
        t_max, lam = self.stages[self.stage_idx].t_max, self.stages[self.stage_idx].lam
        if self.workers:
            import ray

            weights = {k: v.cpu() for k, v in self.model.state_dict().items()}
            share = -(-t_max // len(self.workers))
            parts = ray.get([w.collect.remote(weights, self.model.describe(), share,
                                              self.cfg.ppo.gamma, lam)
                             for w in self.workers])
        else:  # each scene's share of T_max in proportion to its environments
            n = self.cfg.n_envs
            parts = [c.collect(self.model, -(-t_max * c.sim.E // n), self.cfg.ppo.gamma, lam)
                     for c in self.collectors]
        return merge(parts, self.model.has_lidar, self.cfg.device)

    # ---------------------------------------------------------------------- main loop
    def run(self, progress: Callable[[int, int], None] | None = None,
            max_iterations: int | None = None) -> None:
        """Train to the budget (or stop after `max_iterations` more iterations, checkpointing)."""
        self.out.mkdir(parents=True, exist_ok=True)
        (self.out / "config.json").write_text(json.dumps(self.cfg.to_json(self.stages), indent=2) + "\n")
        last_ckpt = time.monotonic()
        old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}

        def stop(signum: int, frame: object) -> None:
            self._stop = True

        for s in old:
            signal.signal(s, stop)
        try:
            stop_at = None if max_iterations is None else self.iteration + max_iterations
            while self.stage_idx < len(self.stages) and not self._stop:
                if stop_at is not None and self.iteration >= stop_at:
                    break
                st = self.stages[self.stage_idx]
                if self.stage_samples >= st.budget:
                    if self.stage_idx + 1 < len(self.stages):
                        self._save_policy(f"policy_{st.name}.pt")
                        self._next_stage()
                        continue
                    break
                t0 = time.perf_counter()
                batch, stats = self.rollout()
                t1 = time.perf_counter()
                ustats = update(self.model, self.opt_pi, self.opt_v, batch, self.beta, self.cfg.ppo,
                                self.gen, self.cfg.device, self.cfg.learner)
                t2 = time.perf_counter()
                self.beta = ustats["beta"]
                self.iteration += 1
                self.samples += len(batch)
                self.stage_samples += len(batch)
                row = {"iteration": self.iteration, "stage": st.name, "samples_total": self.samples,
                       "stage_samples": self.stage_samples, "episodes_total": int(self._episodes()),
                       **stats, **ustats, "rollout_s": t1 - t0, "update_s": t2 - t1,
                       "samples_per_s": len(batch) / (t2 - t0)}
                if self.cfg.eval_every and self.iteration % self.cfg.eval_every == 0:
                    row.update(self._select(st))
                with open(self.out / METRICS, "a") as f:
                    f.write(json.dumps(row) + "\n")
                if progress:
                    progress(self.samples, self.cfg.budget)
                due = time.monotonic() - last_ckpt >= self.cfg.checkpoint_every_s or (
                    self.cfg.checkpoint_every_iter and self.iteration % self.cfg.checkpoint_every_iter == 0)
                if due:
                    self.save()
                    last_ckpt = time.monotonic()
            self.save()
        finally:
            for s, h in old.items():
                signal.signal(s, h)

    def _episodes(self) -> int:
        if self.workers:
            import ray

            return self._episode_count + sum(ray.get([w.episodes.remote() for w in self.workers]))
        return self._episode_count + sum(c.sim.episodes for c in self.collectors)

    # --------------------------------------------------------------------- checkpoints
    def _collector_states(self) -> list[dict[str, Any]]:
        if self.workers:
            import ray

            return list(ray.get([w.state_dict.remote() for w in self.workers]))
        return [c.state_dict(with_generator=False) for c in self.collectors]

    def _load_collector_states(self, states: list[dict[str, Any]]) -> None:
        if self.workers:
            import ray

            if len(states) != len(self.workers):
                raise UserInputError(f"checkpoint has {len(states)} rollout workers, this run "
                                     f"{len(self.workers)}")
            ray.get([w.load_state_dict.remote(st) for w, st in zip(self.workers, states, strict=True)])
        else:
            if len(states) != len(self.collectors):
                raise UserInputError(f"checkpoint of a {len(states)}-worker Ray run; resume it with "
                                     "--backend ray")
            for c, state in zip(self.collectors, states, strict=True):
                c.load_state_dict(state)

    def _atomic_save(self, obj: dict[str, Any], name: str) -> None:
        (self.out / name).parent.mkdir(parents=True, exist_ok=True)
        write_compressed(obj, self.out / name)

    @torch.no_grad()
    def _select(self, st: StagePlan) -> dict[str, float]:
        """Model selection on the stage's own training scene; keeps the best actor of the stage."""
        self.model.eval()
        det = evaluate_policy(self.model, st.scene, lidar=st.lidar, comm=st.comm, comm_range=st.comm_range,
                              goal_floor=st.goal_floor, n_envs=mean_action_envs(st.layout),
                              max_steps=self.cfg.max_steps,
                              deterministic=True, motion=st.motion, visibility=st.visibility,
                              layout=st.layout)
        smp = evaluate_policy(self.model, st.scene, lidar=st.lidar, comm=st.comm, comm_range=st.comm_range,
                              goal_floor=st.goal_floor, n_envs=2,
                              max_steps=self.cfg.max_steps, deterministic=False, seed=self.iteration,
                              motion=st.motion, visibility=st.visibility, layout=st.layout)
        score = (det["success_rate"] - det["collision_rate"]
                 + 2 * (smp["success_rate"] - smp["collision_rate"])) / 3
        extra: dict[str, float] = {}
        if st.rehearsal:  # the rehearsed crossing counts as much as the stage's own scene
            lo, hi = st.rehearsal_scale
            reh = [evaluate_policy(self.model, "stage1", lidar=st.lidar, comm=st.comm,
                                   comm_range=st.comm_range, goal_floor=st.goal_floor, n_envs=1,
                                   max_steps=self.cfg.max_steps, deterministic=True, motion=st.motion,
                                   visibility=st.visibility, scale=(k, k), uavs=st.rehearsal_uavs)
                   for k in sorted({lo, (lo + hi) / 2, hi})]
            r_score = float(np.mean([d["success_rate"] - d["collision_rate"] for d in reh]))
            extra = {"eval_rehearsal_success": float(np.mean([d["success_rate"] for d in reh])),
                     "eval_rehearsal_collision": float(np.mean([d["collision_rate"] for d in reh])),
                     "eval_own_score": score, "eval_rehearsal_score": r_score}
            score = (score + r_score) / 2
        self.model.train()
        if self.cfg.snapshots and st.lidar:
            actor = self.model.actor.state_dict()
            self._save_policy(f"{SNAPSHOTS}/iter{self.iteration:05d}.pt", actor,
                              {"iteration": self.iteration, "samples": self.samples, "score": score})
        if self.best is None or score >= self.best["score"]:
            self.best = {"score": score, "iteration": self.iteration, "samples": self.samples,
                         "actor": {k: v.detach().clone() for k, v in self.model.actor.state_dict().items()}}
            if self.stage_idx + 1 < len(self.stages):  # the next stage starts from it: keep its critic
                critic = self.model.critic.state_dict()
                self.best["critic"] = {k: v.detach().clone() for k, v in critic.items()}
        return {"eval_success_mean_action": det["success_rate"],
                "eval_collision_mean_action": det["collision_rate"],
                "eval_success_sampled": smp["success_rate"], "eval_collision_sampled": smp["collision_rate"],
                "eval_score": score, "best_iteration": float(self.best["iteration"]), **extra}

    def _save_policy(self, name: str, actor: dict[str, torch.Tensor] | None = None,
                     selected: dict[str, Any] | None = None) -> None:
        """The shipped policy: the stage's best evaluated actor (the current one without
        evaluations), float32, with how far the run had got; or `actor` as `selected` (snapshots)."""
        st = self.stages[self.stage_idx]
        if actor is None:
            actor = self.best["actor"] if self.best is not None else self.model.actor.state_dict()
            selected = ({"iteration": self.best["iteration"], "samples": self.best["samples"],
                         "score": self.best["score"]} if self.best is not None
                        else {"iteration": self.iteration, "samples": self.samples, "score": None})
        self._atomic_save({"method": self.cfg.method, "stage": st.name, "schema": CHECKPOINT_SCHEMA,
                           "learner_version": LEARNER_VERSION,
                           "network": self.model.describe(), "comm": st.comm, "comm_range": st.comm_range,
                           "goal_floor": st.goal_floor,
                           "motion": st.motion, "visibility": st.visibility,
                           "scale": list(st.scale), "rehearsal": st.rehearsal,
                           "rehearsal_scale": list(st.rehearsal_scale),
                           "rehearsal_uavs": None if st.rehearsal_uavs is None else list(st.rehearsal_uavs),
                           **st.layout.fields(),
                           "actor": actor,
                           "samples": self.samples,
                           "iteration": self.iteration,
                           "selected": selected, "stage_budget": st.budget,
                           "stage_samples": self.stage_samples,
                           "finished": self.stage_samples >= st.budget}, name)

    def save(self) -> None:
        (self.out / SELECTED).unlink(missing_ok=True)  # chosen among fewer iterations than now exist
        best = self.best
        if self.stages[self.stage_idx].lidar:
            # what the bench can fly, as far as the run has got; written first, and the selected
            # actor lives there only (the checkpoint keeps its score and iteration)
            self._save_policy("policy.pt")
            if best is not None:
                best = {k: v for k, v in best.items() if k not in ("actor", "critic")}
                best["actor_in"] = "policy.pt"
        self._atomic_save({
            "method": self.cfg.method, "schema": CHECKPOINT_SCHEMA, "learner_version": LEARNER_VERSION,
            "learner": dataclasses.asdict(self.cfg.learner), "config": self.cfg.to_json(self.stages),
            "network": self.model.describe(),
            "stage_idx": self.stage_idx, "iteration": self.iteration, "samples": self.samples,
            "stage_samples": self.stage_samples, "beta": self.beta,
            "model": self.model.state_dict(), "opt_pi": self.opt_pi.state_dict(),
            "opt_v": self.opt_v.state_dict(), "collector": self._collector_states(),
            "episode_count": self._episode_count,
            "torch_rng": torch.get_rng_state(), "gen": self.gen.get_state(),
            "np_rng": self.rng.bit_generator.state, "best": best,
        }, CHECKPOINT)

    def _load_best(self, best: dict[str, Any] | None, path: Path) -> dict[str, Any] | None:
        """The checkpoint's selected actor, from `policy.pt` where `save` left it there."""
        if best is None or "actor_in" not in best:
            return best
        policy = path.parent / best["actor_in"]
        try:
            pol = read_checkpoint(policy)
        except (OSError, EOFError, RuntimeError) as exc:
            raise UserInputError(f"{policy}: the run's selected actor is unreadable ({exc})") from None
        if pol.get("selected", {}).get("iteration") != best["iteration"]:
            # only after a crash between the two writes: selection starts again from here
            log.warning("%s: selected iteration %s, the checkpoint's %s; model selection restarts",
                        policy, pol.get("selected", {}).get("iteration"), best["iteration"])
            return None
        return {k: v for k, v in best.items() if k != "actor_in"} | {"actor": pol["actor"]}

    def load(self, path: Path, keep_learner: bool = False) -> None:
        """Resume from the checkpoint at `path`: exactly, under the run's own learner rules, which the
        config must repeat (`keep_learner`: this config's rules instead, for a probe that branches
        one start under several)."""
        try:
            ck = read_checkpoint(path)
        except FileNotFoundError:
            raise UserInputError(f"{path}: no checkpoint to resume from") from None
        except Exception as exc:  # truncated or not a torch file
            raise UserInputError(f"{path}: not a readable checkpoint ({type(exc).__name__}: {exc})") from None
        if not isinstance(ck, dict) or "method" not in ck or "model" not in ck:
            raise UserInputError(f"{path}: not a cacda_bench training checkpoint")
        if ck["method"] != self.cfg.method:
            raise UserInputError(f"{path}: checkpoint of method {ck['method']!r}, not {self.cfg.method!r}")
        version = int(ck.get("learner_version", 1))
        if version != LEARNER_VERSION:
            raise UserInputError(f"{path.parent}: a run of learner version {version}; this code trains "
                                 f"with learner version {LEARNER_VERSION} (train/trainer.py LEARNER_VERSION) "
                                 "and resumes only its own runs: start a new run in another folder")
        schema = int(ck.get("schema", 1))
        if schema != CHECKPOINT_SCHEMA:
            raise UserInputError(f"{path}: checkpoint schema {schema}, which this code cannot read "
                                 f"(it reads schema {CHECKPOINT_SCHEMA})")
        run_learner = Learner(**ck["learner"])
        if run_learner != self.cfg.learner and not keep_learner:
            asked = [f"--{k.replace('_', '-')} {v}" for k, v in dataclasses.asdict(self.cfg.learner).items()
                     if v != getattr(run_learner, k)]
            raise UserInputError(f"{path}: {', '.join(asked)} differs from the run's learner "
                                 f"{dataclasses.asdict(run_learner)}; a run keeps its learner's rules")
        if ck["network"].get("arch_version") != ARCH_VERSION:
            raise UserInputError(f"{path}: network version {ck['network'].get('arch_version')} "
                                 f"differs from this code's {ARCH_VERSION}")
        if ck["config"]["seed"] != self.cfg.seed or ck["config"]["n_envs"] != self.cfg.n_envs:
            raise UserInputError(f"{path}: checkpoint seed/envs {ck['config']['seed']}/"
                                 f"{ck['config']['n_envs']} differ from the requested "
                                 f"{self.cfg.seed}/{self.cfg.n_envs}")
        old_budget = int(ck["config"]["budget"])
        if self.cfg.budget < old_budget:
            raise UserInputError(f"{path}: --budget {self.cfg.budget} is below the checkpoint's "
                                 f"{old_budget}; a resume may only extend a run")
        # the recorded stages stand; a larger budget extends the last stage only
        self.stages = [StagePlan(**{**s, "scale": tuple(s.get("scale", (1.0, 1.0))),
                                    "rehearsal_scale": tuple(s.get("rehearsal_scale", (1.0, 1.0))),
                                    "proximity": tuple(s.get("proximity", (0.0, 0.0))),
                                    "t_max": int(s.get("t_max", ck["config"]["ppo"]["t_max"])),
                                    "lam": float(s.get("lam", ck["config"]["ppo"]["lam"])),
                                    "lr_v": float(s.get("lr_v", ck["config"]["ppo"]["lr_v"])),
                                    "rehearsal_uavs": (None if s.get("rehearsal_uavs") is None
                                                       else tuple(s["rehearsal_uavs"]))})
                       for s in ck["config"]["stages"]]
        recorded = tuple(ck["config"].get("stage1_scale", (1.0, 1.0)))
        if tuple(self.cfg.stage1_scale) != recorded:
            raise UserInputError(f"{path}: --stage1-scale {' '.join(map(str, self.cfg.stage1_scale))} "
                                 f"differs from the run's {' '.join(map(str, recorded))}")
        stage_idx, stage_samples = int(ck["stage_idx"]), int(ck["stage_samples"])
        last = self.stages[-1]
        r = self.cfg.stage2_rehearsal
        rehearsal = Rehearsal(r, _rehearsal_scale(r, self.cfg.rehearsal_scale, self.cfg.stage1_scale),
                              self.cfg.rehearsal_uavs if r else None)
        # (flag, requested, the last stage's, its part of a new stage's name)
        models = (("motion", self.cfg.motion, last.motion, str),
                  ("visibility", self.cfg.visibility, last.visibility, str),
                  ("rotate-layout", self.cfg.rotate_layout, last.rotate,
                   lambda v: "rotate" if v else "fixed"),
                  ("shift-layout", float(self.cfg.layout_shift), float(last.shift), lambda v: f"shift{v:g}"),
                  ("random-obstacles", self.cfg.random_obstacles, last.random_obstacles,
                   lambda v: "randobst" if v else "fixedobst"),
                  ("moving-obstacles", self.cfg.moving_obstacles, last.moving_obstacles,
                   lambda v: f"moving{v}"),
                  ("goal-obstacles", self.cfg.goal_obstacles, last.goal_obstacles, lambda v: f"goal{v}"),
                  ("goal-starts", float(self.cfg.goal_starts), float(last.goal_starts),
                   lambda v: f"gstart{v:g}"),
                  ("scatter-obstacles", self.cfg.scatter_obstacles, last.scatter_obstacles,
                   lambda v: "scatter" if v else "placed"),
                  ("sigma", float(self.cfg.sigma), float(last.sigma), lambda v: f"sigma{v:g}"),
                  ("clearance", float(self.cfg.clearance), float(last.clearance), lambda v: f"clear{v:g}"),
                  ("proximity", _prox(self.cfg.proximity), _prox(last.proximity),
                   lambda v: f"prox{v[0]:g}-{v[1]:g}"),
                  ("t-max", int(self.cfg.ppo.t_max), int(last.t_max), lambda v: f"tmax{v}"),
                  ("gae-lambda", float(self.cfg.ppo.lam), float(last.lam), lambda v: f"lam{v:g}"),
                  ("critic-lr", float(self.cfg.ppo.lr_v), float(last.lr_v), lambda v: f"lrv{v:g}"),
                  ("comm-range", self.cfg.comm_range, last.comm_range,
                   lambda v: "commall" if v is None else f"comm{v:g}"),
                  ("goal-floor", float(self.cfg.goal_floor), float(last.goal_floor),
                   lambda v: f"gfloor{v:g}"),
                  ("stage2-rehearsal", rehearsal,
                   Rehearsal(last.rehearsal, last.rehearsal_scale, last.rehearsal_uavs), lambda v: v.name()))
        changed = [(flag, new, old, name) for flag, new, old, name in models if new != old]
        if changed:
            # the current stage ends where it is; the rest of the budget is a new stage in these models
            if stage_idx != len(self.stages) - 1 or self.cfg.budget <= int(ck["samples"]):
                flag, new, was, _ = changed[0]
                raise UserInputError(
                    f"{path}: --{flag} {new} differs from the run's {was}; "
                    f"a run changes its {flag} model only in its last stage and for a --budget above "
                    f"the {int(ck['samples'])} samples it has")
            self.stages[-1] = dataclasses.replace(last, budget=stage_samples)
            self.stages.append(dataclasses.replace(
                last, name="_".join([last.name, *(name(new) for _, new, _, name in changed)]),
                budget=self.cfg.budget - int(ck["samples"]), motion=self.cfg.motion,
                visibility=self.cfg.visibility, **self.cfg.layout.fields(), sigma=float(self.cfg.sigma),
                clearance=float(self.cfg.clearance), proximity=_prox(self.cfg.proximity),
                t_max=int(self.cfg.ppo.t_max), lam=float(self.cfg.ppo.lam), lr_v=float(self.cfg.ppo.lr_v),
                comm_range=self.cfg.comm_range, goal_floor=float(self.cfg.goal_floor), rehearsal=rehearsal.n,
                rehearsal_scale=rehearsal.scale, rehearsal_uavs=rehearsal.uavs,
                carry=bool(self.cfg.carry_optimizer)))
        elif self.cfg.carry_optimizer and not self.stages[-1].carry:
            raise UserInputError(f"{path}: --carry-optimizer, but this resume starts no new stage (every "
                                 f"setting is the run's stage {self.stages[-1].name}'s); it applies to the "
                                 "stage a resume with another setting starts")
        if not changed and self.cfg.budget > old_budget:
            last = self.stages[-1]
            self.stages[-1] = dataclasses.replace(last, budget=last.budget + self.cfg.budget - old_budget)
        self.stage_idx = int(ck["stage_idx"])
        if ck["network"]["lidar"] != self.stages[self.stage_idx].lidar:
            raise UserInputError(f"{path}: network {ck['network']} does not match stage "
                                 f"{self.stages[self.stage_idx].name}")
        net = ck["network"]
        self.model = ActorCritic(lidar=net["lidar"], sigma=net["sigma"]).to(self.cfg.device)
        self._build_stage(fresh_model=False)
        self.model.load_state_dict(ck["model"])
        self.opt_pi.load_state_dict(ck["opt_pi"])
        self.opt_v.load_state_dict(ck["opt_v"])
        self._set_critic_lr()
        # checkpoints written before the rollout/learner split hold one local collector's state
        self._load_collector_states(ck.get("collector") or [{"sim": ck["sim"], "ep_return": ck["ep_return"]}])
        self._episode_count = int(ck["episode_count"])
        self.iteration, self.samples = int(ck["iteration"]), int(ck["samples"])
        self.stage_samples, self.beta = int(ck["stage_samples"]), float(ck["beta"])
        torch.set_rng_state(ck["torch_rng"])
        self.gen.set_state(ck["gen"])
        self.rng.bit_generator.state = ck["np_rng"]
        self.best = self._load_best(ck.get("best"), path)
        # metrics beyond the checkpoint belong to an interrupted iteration: drop them
        mpath = self.out / METRICS
        if mpath.exists():
            rows = [r for r in mpath.read_text().splitlines()
                    if r and json.loads(r)["iteration"] <= self.iteration]
            mpath.write_text("".join(r + "\n" for r in rows))


@torch.no_grad()
def mean_actions(model: ActorCritic, sim: Sim2D, obs: dict[str, np.ndarray] | None = None) -> np.ndarray:
    """(E, N, 2) the actor's mean actions for the active UAVs of `sim` (zeros for the others), from
    `obs` where given (sim.observation()'s arrays, changed by a probe), else sim's observation now."""
    obs = sim.observation() if obs is None else obs
    acted = sim.status == ACTIVE
    low = np.concatenate([obs["goal"][acted], obs["neighbor"][acted], obs["velocity"][acted]], axis=1)
    dev = next(model.parameters()).device
    lid = torch.from_numpy(obs["lidar"][acted]).to(dev) if model.has_lidar else None
    act = np.zeros((sim.E, sim.N, 2))
    act[acted] = model.mean(lid, torch.from_numpy(low).to(dev)).cpu().numpy()
    return act


@torch.no_grad()
def evaluate_policy(model: ActorCritic, scene: str, *, lidar: bool, comm: bool,
                    comm_range: float | None = None, goal_floor: float = 0.0, n_envs: int = 2,
                    max_steps: int = 1000, deterministic: bool = True, seed: int = 0,
                    motion: str = "unicycle", visibility: str = "full",
                    scale: tuple[float, float] = (1.0, 1.0),
                    layout: Layout = FIXED_LAYOUT, uavs: tuple[int, int] | None = None) -> dict[str, float]:
    """One episode of every environment in the 2-D simulator: with the mean action
    (`deterministic`) or sampling as in training, to the time cap (EVAL_S_PER_M, EVAL_SLACK_S) or
    `max_steps`, whichever is shorter. Rates are per UAV episode (of the UAVs flying)."""
    spec = load_scene(scene)
    legs = [float(np.hypot(*(np.subtract(u.goal, u.start)))) for u in spec.uavs]
    dt = Sim2DConfig.dt
    cap = math.ceil((EVAL_S_PER_M * max(legs) * max(scale) + EVAL_SLACK_S) / dt)
    sim = Sim2D(Sim2DConfig(scene=scene, n_envs=n_envs, max_steps=min(max_steps, cap), lidar=lidar,
                            comm=comm, comm_range=comm_range, goal_floor=goal_floor, motion=motion,
                            visibility=visibility, seed=seed,
                            scale=scale, uavs=uavs, **layout.fields()), scene=spec)
    gen = torch.Generator().manual_seed(seed)
    while not sim.finished().all():
        act = mean_actions(model, sim)
        if not deterministic:  # in float32, as the network's output
            acted = sim.status == ACTIVE
            mean = torch.from_numpy(act[acted].astype(np.float32))
            act[acted] = (mean + model.sigma * torch.randn(mean.shape, generator=gen)).numpy()
        sim.step(act)
    total = int(np.sum(sim.status != ABSENT))
    return {"success_rate": float(np.sum(sim.status == ARRIVED)) / total,
            "collision_rate": float(np.sum(sim.status == COLLIDED)) / total,
            "timeout_rate": float(np.sum(sim.status == ACTIVE)) / total,
            "steps": float(sim.t.max())}
