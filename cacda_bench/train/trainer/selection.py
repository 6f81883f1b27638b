"""Model selection: the in-loop evaluation of the actor on the stage's own training scene (and CRL's rehearsed
crossing), and the evaluation episodes it flies."""

from __future__ import annotations

import math

import numpy as np
import torch

from cacda_bench.model.scene import load_scene
from cacda_bench.policies.network import ActorCritic
from cacda_bench.task.layout import FIXED_LAYOUT, Layout
from cacda_bench.train.sim2d import (
    ABSENT,
    ACTIVE,
    ARRIVED,
    COLLIDED,
    Sim2D,
    Sim2DConfig,
)
from cacda_bench.train.trainer.config import EVAL_S_PER_M, EVAL_SLACK_S, SNAPSHOTS
from cacda_bench.train.trainer.curriculum import StagePlan, mean_action_envs
from cacda_bench.train.trainer.state import TrainerState


class Selection(TrainerState):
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
