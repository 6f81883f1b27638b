"""Rollout collection, separable from the learner: a `Collector` owns environments and steps them
with the current policy; `merge` joins collectors' samples into one batch. Locally one collector
holds every environment; with `--backend ray` each Ray actor holds a share of them (seeded
apart), and the learner broadcasts the weights each iteration."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

from cacda_bench.policies.network import ActorCritic
from cacda_bench.train.ppo import Batch, gae
from cacda_bench.train.sim2d import ACTIVE, ARRIVED, COLLIDED, Sim2D, Sim2DConfig


class Collector:
    def __init__(self, sim: Sim2D, gen: torch.Generator):
        self.sim = sim
        self.gen = gen
        self.ep_return = np.zeros((sim.E, sim.N))

    def state_dict(self, with_generator: bool = True) -> dict[str, Any]:
        d: dict[str, Any] = {"sim": self.sim.state_dict(), "ep_return": self.ep_return.copy()}
        if with_generator:
            d["gen"] = self.gen.get_state()
        return d

    def load_state_dict(self, d: dict[str, Any]) -> None:
        self.sim.load_state_dict(d["sim"])
        self.ep_return[...] = d["ep_return"]
        if "gen" in d:
            self.gen.set_state(d["gen"])

    @staticmethod
    def _tensors(
        model: ActorCritic, obs: dict[str, np.ndarray], mask: np.ndarray
    ) -> tuple[torch.Tensor | None, torch.Tensor]:
        dev = next(model.parameters()).device
        low = np.concatenate([obs["goal"][mask], obs["neighbor"][mask], obs["velocity"][mask]], axis=1)
        lidar = torch.from_numpy(obs["lidar"][mask]).to(dev) if model.has_lidar else None
        return lidar, torch.from_numpy(low).to(dev)

    @torch.no_grad()
    def collect(self, model: ActorCritic, t_max: int, gamma: float, lam: float) -> dict[str, Any]:
        """Step the environments until >= t_max samples; returns numpy arrays and statistics.

        One actor and one critic pass per step: V(s_{t+1}) of a UAV that flies on is the next step's
        value of it; only UAVs whose environment resets at the time cap, and the last step's, are
        valued once more. Where the simulator respawns (dense fields), a UAV that arrived or collided
        flies again from its start once that is clear: a new episode in the same slot."""
        sim = self.sim
        E, N = sim.E, sim.N
        buf: dict[str, list[np.ndarray]] = {
            k: []
            for k in ("lidar", "low", "action", "mean", "reward", "value", "next_value", "terminal", "cut",
                      "acted")
        }
        finished_returns: list[float] = []
        arrived = collided = truncated = respawned = 0
        terms_sum = np.zeros(3)
        n = 0
        c0 = sim.collision_steps
        obs = sim.observation()
        pending = np.zeros((E, N), dtype=bool)  # bootstrapped by this step's values
        while n < t_max:
            acted = sim.status == ACTIVE
            lidar_t, low_t = self._tensors(model, obs, acted)
            mean = model.mean(lidar_t, low_t)
            noise = torch.randn(mean.shape, generator=self.gen).to(mean.device)  # CPU stream, any device
            action = mean + model.sigma * noise
            value = np.zeros((E, N))
            value[acted] = model.value(lidar_t, low_t).cpu().numpy()
            if buf["next_value"]:
                buf["next_value"][-1][pending] = value[pending]
            act_full = np.zeros((E, N, 2))
            act_full[acted] = action.cpu().numpy()
            sim.step(act_full)
            reward = sim.terms.sum(axis=2)
            terms_sum += sim.terms[acted].sum(axis=0)
            terminal = acted & (sim.status != ACTIVE)
            trunc_env = sim.truncated()
            cut = ~acted | (acted & ~terminal & trunc_env[:, None])
            arrived += int(np.sum(terminal & (sim.status == ARRIVED)))
            collided += int(np.sum(terminal & (sim.status == COLLIDED)))
            truncated += int(np.sum(acted & ~terminal & trunc_env[:, None]))
            respawned += int(sim.respawn().sum())
            next_obs = sim.observation()
            next_value = np.zeros((E, N))
            boot = acted & ~terminal
            reset = np.nonzero(sim.finished())[0]
            now = boot.copy()  # valued now: their environment resets before the next step
            now[np.setdiff1d(np.arange(E), reset)] = False
            if now.any():
                next_value[now] = model.value(*self._tensors(model, next_obs, now)).cpu().numpy()
            pending = boot & ~now
            self.ep_return[acted] += reward[acted]
            done_now = terminal | (acted & trunc_env[:, None])
            for e, i in zip(*np.nonzero(done_now), strict=True):
                finished_returns.append(float(self.ep_return[e, i]))
                self.ep_return[e, i] = 0.0
            if model.has_lidar:
                buf["lidar"].append(obs["lidar"][acted])
            buf["low"].append(np.concatenate([obs["goal"], obs["neighbor"], obs["velocity"]], axis=2)[acted])
            buf["action"].append(action.cpu().numpy())
            buf["mean"].append(mean.cpu().numpy())
            for k, v in (
                ("reward", reward),
                ("value", value),
                ("next_value", next_value),
                ("terminal", terminal),
                ("cut", cut),
                ("acted", acted),
            ):
                buf[k].append(v)
            n += int(acted.sum())
            for e in reset:
                sim.reset_env(int(e))
            obs = sim.observation() if len(reset) else next_obs
        if pending.any():  # the last step's live agents are cut and bootstrapped
            buf["next_value"][-1][pending] = model.value(*self._tensors(model, obs, pending)).cpu().numpy()
        buf["cut"][-1] = buf["cut"][-1] | ~buf["terminal"][-1]
        steps = len(buf["reward"])
        grid = {
            k: np.stack(buf[k]).reshape(steps, -1)
            for k in ("reward", "value", "next_value", "terminal", "cut", "acted")
        }
        adv, ret = gae(
            grid["reward"], grid["value"], grid["next_value"], grid["terminal"], grid["cut"], gamma, lam
        )
        mask = grid["acted"]
        return {
            "lidar": np.concatenate(buf["lidar"]) if model.has_lidar else None,
            "low": np.concatenate(buf["low"]),
            "action": np.concatenate(buf["action"]),
            "mean_old": np.concatenate(buf["mean"]),
            "v_old": grid["value"][mask].astype(np.float32),
            "adv": adv[mask].astype(np.float32),
            "ret": ret[mask].astype(np.float32),
            "n": n,
            "slots": steps * E * N,
            "arrived": arrived,
            "collided": collided,
            "truncated": truncated,
            "respawned": respawned,
            "terms_sum": terms_sum,
            "returns": finished_returns,
            "collision_steps": sim.collision_steps - c0,
        }


def merge(parts: list[dict[str, Any]], lidar: bool, device: str) -> tuple[Batch, dict[str, float]]:
    """One batch from collectors' parts (in worker order, so the result is deterministic)."""

    def cat(k: str) -> torch.Tensor:
        return torch.from_numpy(np.concatenate([p[k] for p in parts])).to(device)

    batch = Batch(
        lidar=cat("lidar") if lidar else None,
        low=cat("low"),
        action=cat("action"),
        adv=cat("adv"),
        ret=cat("ret"),
        mean_old=cat("mean_old"),
        v_old=cat("v_old"),
    )
    n = sum(p["n"] for p in parts)
    arrived = sum(p["arrived"] for p in parts)
    collided = sum(p["collided"] for p in parts)
    truncated = sum(p["truncated"] for p in parts)
    terms = np.sum([p["terms_sum"] for p in parts], axis=0)
    returns = [r for p in parts for r in p["returns"]]
    finished = arrived + collided + truncated
    stats = {
        "samples": float(n),
        "episodes_finished": float(finished),
        "episode_return_mean": float(np.mean(returns)) if returns else float("nan"),
        "success_rate": arrived / finished if finished else float("nan"),
        "collision_rate": collided / finished if finished else float("nan"),
        "timeout_rate": truncated / finished if finished else float("nan"),
        "reward_goal": float(terms[0] / n),
        "reward_collision": float(terms[1] / n),
        "reward_angular": float(terms[2] / n),
        "collision_steps_per_1000": 1000.0 * sum(p["collision_steps"] for p in parts) / n,
        # the share of UAV slots that did not fly a step (parked after an arrival or a collision,
        # waiting to respawn, or sitting the episode out)
        "idle_fraction": 1.0 - n / sum(p["slots"] for p in parts),
        "respawned": float(sum(p["respawned"] for p in parts)),
    }
    return batch, stats


class _RemoteCollector:
    """The body of a Ray rollout actor: its own share of environments and its own seed."""

    def __init__(self, sim_cfg: Sim2DConfig, seed: int, threads: int):
        torch.set_num_threads(threads)
        self.collector = Collector(Sim2D(sim_cfg), torch.Generator().manual_seed(seed))
        self.model: ActorCritic | None = None

    def collect(
        self, weights: dict[str, torch.Tensor], net: dict[str, Any], t_max: int, gamma: float, lam: float
    ) -> dict[str, Any]:
        if self.model is None or self.model.has_lidar != net["lidar"]:
            self.model = ActorCritic(lidar=net["lidar"], sigma=net["sigma"])
        self.model.load_state_dict(weights)
        return self.collector.collect(self.model, t_max, gamma, lam)

    def episodes(self) -> int:
        return self.collector.sim.episodes

    def state_dict(self) -> dict[str, Any]:
        return self.collector.state_dict()

    def load_state_dict(self, d: dict[str, Any]) -> None:
        self.collector.load_state_dict(d)


def start_workers(cfg: Any, sim_cfg: Sim2DConfig) -> list[Any]:
    """Ray actors, each with n_envs / workers environments (at least one)."""
    try:
        import ray
    except ImportError:
        from cacda_bench.errors import UserInputError

        raise UserInputError("--backend ray needs Ray: pip install 'cacda_bench[ray]'") from None
    import dataclasses

    ray.init(address=cfg.ray_address, ignore_reinit_error=True, log_to_driver=False)
    actor = ray.remote(_RemoteCollector)
    per = max(1, cfg.n_envs // cfg.ray_workers)
    return [
        actor.remote(dataclasses.replace(sim_cfg, n_envs=per, seed=cfg.seed * 1000 + w + 1),
                     cfg.seed * 1000 + w + 1, 1)
        for w in range(cfg.ray_workers)
    ]
