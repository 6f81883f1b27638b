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
from typing import Any

import numba
import numpy as np
import torch

from cacda_bench.errors import UserInputError
from cacda_bench.model.scene import load_scene
from cacda_bench.policies.files import SELECTED, read_checkpoint, write_compressed
from cacda_bench.policies.network import ARCH_VERSION, ActorCritic, expand_partial
from cacda_bench.task.layout import FIXED_LAYOUT, Layout
from cacda_bench.train.ppo import Batch, Learner, PPOConfig, update
from cacda_bench.train.rollout import Collector, merge, start_workers
from cacda_bench.train.settings import (
    SIGMA,
    StageSettings,
    changes,
    check_lam,
    check_lr,
    check_sigma,
    resolve,
    settings_of,
)
from cacda_bench.train.sim2d import (
    ABSENT,
    ACTIVE,
    ARRIVED,
    COLLIDED,
    Sim2D,
    Sim2DConfig,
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
__all__ = ["SIGMA", "check_lam", "check_lr", "check_sigma"]  # re-exported: train/settings.py declares them


def sim_config(st: StagePlan, cfg: TrainConfig) -> Sim2DConfig:
    """The 2-D simulator of stage `st`'s own scene (its rehearsed crossing: the same with stage 1's scene,
    scale and UAVs, in Trainer._build_stage)."""
    return Sim2DConfig(scene=st.scene, n_envs=cfg.n_envs - st.rehearsal, max_steps=cfg.max_steps,
                       lidar=st.lidar, comm=st.comm, comm_range=st.comm_range, goal_floor=st.goal_floor,
                       collision_terminal=cfg.collision_terminal, motion=st.motion, visibility=st.visibility,
                       seed=cfg.seed, scale=st.scale, reward=st.reward, respawn=cfg.learner.fields == "dense",
                       **st.layout.fields())


def mean_action_envs(layout: Layout, uavs: tuple[int, int] | None = None) -> int:
    """Mean-action episodes of a model-selection evaluation: one in a fixed layout with every UAV;
    ROTATED_EVALS where the layout is turned or shifted or the obstacle field redrawn or crossed by
    random movers, or where each episode flies its own subset of the UAVs (`uavs`; the same draws,
    from the evaluation's fixed seed, every time)."""
    return ROTATED_EVALS if layout.moved or uavs is not None else 1


@dataclass(frozen=True, kw_only=True)
class StagePlan(StageSettings):
    """A stage: its identity (name, scene, network, budget, stage 1's scale, whether it carries the stage
    before's beta and Adam moments) and its settings (train/settings.py), recorded flat in config.json and
    the checkpoint (a setting missing from an older record reads as its default, the paper's)."""

    name: str  # "stage1" | "stage2", and a resume's new stages "<stage>_<changes>"
    scene: str
    lidar: bool
    comm: bool
    budget: int  # samples
    scale: tuple[float, float] = (1.0, 1.0)  # Sim2DConfig.scale of stage 1's crossing (ours)
    # the stage begins with the stage before's KL coefficient beta and Adam moments (ours, a stage that a
    # resume with --carry-optimizer starts); else with Table 2's beta0 and fresh moments
    carry: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "scale", (float(self.scale[0]), float(self.scale[1])))

    @property
    def crossing_scale(self) -> tuple[float, float]:
        """The rehearsed crossing's scale (a stage record always resolves it: train/settings.py resolve)."""
        return self.rehearsal_scale or (1.0, 1.0)


def plan(method: str, budget: int, stage: StageSettings | None = None,
         stage1_scale: tuple[float, float] = (1.0, 1.0)) -> list[StagePlan]:
    """The stages of a new run: CRL's stage 1 (no LiDAR, the crossing scaled by `stage1_scale`) and the
    obstacle-field stage 2 (every method), each with `stage`'s settings (resolved: train/settings.py); the
    layout and the rehearsal apply to stage 2 only."""
    stage = stage or StageSettings()
    moved = dataclasses.asdict(resolve(stage, stage1_scale))
    if method == "cacda-crl":
        half = budget // 2
        first = dataclasses.asdict(resolve(dataclasses.replace(stage, rehearsal=0, **FIXED_LAYOUT.fields()),
                                           stage1_scale))
        return [StagePlan(name="stage1", scene="stage1", lidar=False, comm=True, budget=half,
                          scale=stage1_scale, **first),
                StagePlan(name="stage2", scene="stage2", lidar=True, comm=True, budget=budget - half,
                          **moved)]
    if method == "cacda-drl":
        return [StagePlan(name="stage2", scene="stage2", lidar=True, comm=True, budget=budget, **moved)]
    if method == "ppo-nc":
        return [StagePlan(name="stage2", scene="stage2", lidar=True, comm=False, budget=budget, **moved)]
    raise UserInputError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")


def stage_record(s: dict[str, Any]) -> StagePlan:
    """A stage as config.json and the checkpoint record it (every learner-version-2 record holds every
    setting; JSON's lists read back as tuples)."""
    return StagePlan(**s)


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


class Trainer:
    def __init__(self, cfg: TrainConfig, out: Path):
        self.cfg = cfg
        self.out = out
        lo, hi = cfg.stage1_scale
        if not 0.0 < lo <= hi:
            raise UserInputError(f"--stage1-scale {lo} {hi}: expected 0 < LO <= HI")
        if (lo, hi) != (1.0, 1.0) and cfg.method != "cacda-crl":
            raise UserInputError(f"--stage1-scale: {cfg.method} has no stage 1 (only cacda-crl has)")
        r = cfg.stage.rehearsal
        if r and cfg.method != "cacda-crl":
            raise UserInputError(f"--stage2-rehearsal: {cfg.method} has no stage 1 to rehearse "
                                 "(only cacda-crl has)")
        if not 0 <= r < cfg.n_envs:
            raise UserInputError(f"--stage2-rehearsal {r}: expected 0 <= N < --envs ({cfg.n_envs}), so that "
                                 "some environments fly stage 2's own scene")
        if r and cfg.backend == "ray":
            raise UserInputError("--stage2-rehearsal runs with the local backend only, not --backend ray")
        if cfg.stage.rehearsal_scale is not None:
            rlo, rhi = cfg.stage.rehearsal_scale
            if not r:
                raise UserInputError("--rehearsal-scale: only with --stage2-rehearsal N > 0")
            if not 0.0 < rlo <= rhi:
                raise UserInputError(f"--rehearsal-scale {rlo} {rhi}: expected 0 < LO <= HI")
        if cfg.stage.rehearsal_uavs is not None:
            if not r:
                raise UserInputError("--rehearsal-uavs: only with --stage2-rehearsal N > 0")
            check_uavs(cfg.stage.rehearsal_uavs, load_scene("stage1").n_uavs, "--rehearsal-uavs")
        cfg.stage.check()  # before stage 2 is built, by the flags
        self.stages = plan(cfg.method, cfg.budget, cfg.stage, cfg.stage1_scale)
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
        sim_cfg = sim_config(st, self.cfg)
        self.sim = Sim2D(sim_cfg)
        self.collectors = [Collector(self.sim, self.gen)]
        if st.rehearsal:  # its own noise and scale streams (seed + 1)
            self.collectors.append(Collector(Sim2D(dataclasses.replace(
                sim_cfg, scene="stage1", n_envs=st.rehearsal, scale=st.crossing_scale,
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
            lo, hi = st.crossing_scale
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
                           "rehearsal_scale": list(st.crossing_scale),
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
        self.stages = [stage_record(s) for s in ck["config"]["stages"]]
        recorded = tuple(ck["config"].get("stage1_scale", (1.0, 1.0)))
        if tuple(self.cfg.stage1_scale) != recorded:
            raise UserInputError(f"{path}: --stage1-scale {' '.join(map(str, self.cfg.stage1_scale))} "
                                 f"differs from the run's {' '.join(map(str, recorded))}")
        stage_idx, stage_samples = int(ck["stage_idx"]), int(ck["stage_samples"])
        last = self.stages[-1]
        requested = resolve(self.cfg.stage, self.cfg.stage1_scale)
        changed = changes(requested, settings_of(last))
        if changed:
            # the current stage ends where it is; the rest of the budget is a new stage in these settings
            if stage_idx != len(self.stages) - 1 or self.cfg.budget <= int(ck["samples"]):
                flag, new, was, _ = changed[0]
                raise UserInputError(
                    f"{path}: --{flag} {new} differs from the run's {was}; "
                    f"a run changes its {flag} model only in its last stage and for a --budget above "
                    f"the {int(ck['samples'])} samples it has")
            self.stages[-1] = dataclasses.replace(last, budget=stage_samples)
            self.stages.append(dataclasses.replace(
                last, name="_".join([last.name, *(part for _, _, _, part in changed)]),
                budget=self.cfg.budget - int(ck["samples"]), carry=bool(self.cfg.carry_optimizer),
                **dataclasses.asdict(requested)))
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
