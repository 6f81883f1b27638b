"""The training loop: a stage built and its successor begun, rollouts, Algorithm 1's updates, metrics and
checkpoints on time."""

from __future__ import annotations

import dataclasses
import json
import signal
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
import numpy as np
import torch

from cacda_bench.errors import UserInputError
from cacda_bench.model.scene import load_scene
from cacda_bench.policies.network import ActorCritic, expand_partial
from cacda_bench.task.layout import FIXED_LAYOUT
from cacda_bench.train.ppo import Batch, update
from cacda_bench.train.rollout import Collector, merge, start_workers
from cacda_bench.train.sim2d import (
    Sim2D,
    check_uavs,
)
from cacda_bench.train.trainer.checkpoint import Checkpoints
from cacda_bench.train.trainer.config import METRICS, TrainConfig
from cacda_bench.train.trainer.curriculum import plan, sim_config
from cacda_bench.train.trainer.selection import Selection


class Trainer(Checkpoints, Selection):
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
