"""A PettingZoo Parallel env over `Sim`: the paper's task, flown through the offboard path.

Each policy step (0.1 s by default): for every offboard tick in it, each agent's action
[vx, wz] plus the height PID's vz (from the altitude read with §4.1's N(0, σ_h) noise) goes out as
MAVROS's body-frame SET_POSITION_TARGET_LOCAL_NED; then the physics and the PX4 cascade run.

Agents: `uav0` ... `uav{n-1}`. An agent that arrives (‖p − g‖ < d_g) or collides (a MuJoCo
contact with another UAV or with the world) terminates and leaves `agents`; its vehicle keeps
receiving zero-velocity setpoints and hovers in place (Long et al.'s robots stop likewise).
Truncation at `max_steps`. Reset: `Sim`'s reset state (airborne at the scene altitude, hovering).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium
import numpy as np
from pettingzoo import ParallelEnv

from cacda_bench.errors import UserInputError
from cacda_bench.offboard.height_pid import HeightPid, HeightPidGains
from cacda_bench.offboard.mavros import body_velocity_setpoint
from cacda_bench.sim.timing import Timing
from cacda_bench.sim.world import Sim
from cacda_bench.task.observation import (
    ACTION_HIGH,
    ACTION_LOW,
    LIDAR_BEAMS,
    LIDAR_FRAMES,
    LIDAR_RANGE,
    OBSERVATION_LAYOUT,
    to_body,
)
from cacda_bench.task.reward import RewardConfig, reward_terms


def parallel_env(scene: str = "hover", **kwargs: Any) -> CacdaParallelEnv:
    """The paper's multi-UAV task in `scene` as a PettingZoo ParallelEnv (see CacdaParallelEnv)."""
    return CacdaParallelEnv(scene=scene, **kwargs)


class CacdaParallelEnv(ParallelEnv):
    """Args:
        scene: scene name or path. vehicle: asset override.
        policy_dt: policy period, s (0.1, the paper's).
        max_steps: policy steps before truncation.
        height_noise_std: σ_h of the altitude the height PID reads, m (§4.1: 0.1).
        height_gains: the height PID's gains.
        params, params_file: PX4 parameter overrides / a QGroundControl `.params` file.
    """

    metadata = {"name": "cacda_v1", "render_modes": []}

    def __init__(self, scene: str = "hover", *, vehicle: str | None = None, policy_dt: float = 0.1,
                 max_steps: int = 1000, height_noise_std: float = 0.1,
                 height_gains: HeightPidGains | None = None, params: dict[str, float] | None = None,
                 params_file: str | None = None, reward: RewardConfig | None = None):
        if max_steps < 1:
            raise UserInputError(f"max_steps must be >= 1, got {max_steps}")
        if not height_noise_std >= 0.0:
            raise UserInputError(f"height_noise_std must be >= 0 m, got {height_noise_std}")
        self.sim = Sim(scene, vehicle=vehicle, params=params, params_file=params_file,
                       timing=Timing(policy_dt=policy_dt))
        self.max_steps = max_steps
        self.height_noise_std = height_noise_std
        self.reward_cfg = reward or RewardConfig()
        self._height_gains = height_gains or HeightPidGains()
        n = self.sim.n
        self.possible_agents = [f"uav{i}" for i in range(n)]
        self.agents: list[str] = []
        self._obs_space = gymnasium.spaces.Dict({
            f.name: gymnasium.spaces.Box(f.low, f.high, f.shape, dtype=np.float32)
            for f in OBSERVATION_LAYOUT
        })
        self._act_space = gymnasium.spaces.Box(ACTION_LOW, ACTION_HIGH, dtype=np.float32)
        self._goals = np.array([u.goal for u in self.sim.scene.uavs])
        self._rng = np.random.default_rng()
        self._pids = [HeightPid(self._height_gains) for _ in range(n)]
        self._actions = np.zeros((n, 2))
        self._lidar = np.full((n, LIDAR_FRAMES, LIDAR_BEAMS), LIDAR_RANGE, dtype=np.float32)
        self._t = 0

    def observation_space(self, agent: str) -> gymnasium.spaces.Dict:
        return self._obs_space

    def action_space(self, agent: str) -> gymnasium.spaces.Box:
        return self._act_space

    # ----------------------------------------------------------------------------- API
    def reset(self, seed: int | None = None, options: dict | None = None
              ) -> tuple[dict[str, dict[str, np.ndarray]], dict[str, dict[str, Any]]]:
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self.sim.reset()
        for p in self._pids:
            p.reset()
        self._actions[:] = 0.0
        self._t = 0
        self.agents = list(self.possible_agents)
        self._done = np.zeros(self.sim.n, dtype=bool)
        self._dist = self._goal_dist()
        self._dn = self._neighbor_dist()
        obs = {a: self._observe(i) for i, a in enumerate(self.possible_agents)}
        return obs, {a: self._info(i, False, False) for i, a in enumerate(self.possible_agents)}

    def step(self, actions: dict[str, np.ndarray]) -> tuple[dict, dict, dict, dict, dict]:
        for agent, act in actions.items():
            if agent not in self.agents:
                raise UserInputError(f"action for {agent!r}, which is not an active agent")
            a = np.asarray(act, dtype=np.float64).reshape(-1)
            if a.shape != (2,) or not np.all(np.isfinite(a)):
                raise UserInputError(f"action for {agent}: expected 2 finite numbers [vx, wz], got {act!r}")
            i = self.possible_agents.index(agent)
            self._actions[i] = np.clip(a, ACTION_LOW, ACTION_HIGH)
        timing = self.sim.timing
        ticks = timing.policy_steps // timing.offboard_steps
        uu = np.zeros(self.sim.n, dtype=bool)
        uw = np.zeros(self.sim.n, dtype=bool)
        for _ in range(ticks):
            self._send_setpoints(1.0 / timing.offboard_hz)
            self.sim.advance(timing.offboard_steps)
            c_uu, c_uw = self.sim.contacts()
            uu |= c_uu
            uw |= c_uw
        self._t += 1
        dist, dn = self._goal_dist(), self._neighbor_dist()
        obs, rew, term, trunc, info = {}, {}, {}, {}, {}
        for agent in self.agents:
            i = self.possible_agents.index(agent)
            terms = reward_terms(self._dist[i], dist[i], self._dn[i], dn[i], math.inf,
                                 self._actions[i, 1], self.reward_cfg)
            if uu[i] or uw[i]:
                terms["collision"] = self.reward_cfg.R_c
            arrived = dist[i] < self.reward_cfg.d_g
            collided = bool(uu[i] or uw[i])
            obs[agent] = self._observe(i)
            rew[agent] = float(sum(terms.values()))
            term[agent] = bool(arrived or collided)
            trunc[agent] = self._t >= self.max_steps
            info[agent] = self._info(i, bool(uu[i]), bool(uw[i]))
            info[agent]["reward_terms"] = terms
            info[agent]["arrived"] = bool(arrived)
        self._dist, self._dn = dist, dn
        for agent in list(self.agents):
            if term[agent] or trunc[agent]:
                i = self.possible_agents.index(agent)
                self._done[i] = True
                self._actions[i] = 0.0
                self.agents.remove(agent)
        return obs, rew, term, trunc, info

    def render(self) -> None:
        return None

    def close(self) -> None:
        return None

    # ----------------------------------------------------------------------------- internals
    def _send_setpoints(self, dt: float) -> None:
        pos = self.sim.positions()
        alt_sp = self.sim.scene.altitude
        noise = self._rng.normal(0.0, self.height_noise_std, self.sim.n) if self.height_noise_std else \
            np.zeros(self.sim.n)
        for i in range(self.sim.n):
            vz = self._pids[i].update(alt_sp, pos[i, 2] + noise[i], dt)
            vx, wz = self._actions[i]
            msg = body_velocity_setpoint(vx, 0.0, vz, wz, target_system=i + 1,
                                         time_boot_ms=int(self.sim.time * 1000))
            self.sim.send(i, msg)

    def _goal_dist(self) -> np.ndarray:
        return np.linalg.norm(self.sim.positions()[:, :2] - self._goals, axis=1)

    def _neighbor_dist(self) -> np.ndarray:
        p = self.sim.positions()[:, :2]
        d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
        np.fill_diagonal(d, np.inf)
        return d.min(axis=1) if self.sim.n > 1 else np.full(1, np.inf)

    def _observe(self, i: int) -> dict[str, np.ndarray]:
        pos = self.sim.positions()
        yaw = self.sim.yaws()[i]
        goal = to_body(self._goals[i] - pos[i, :2], yaw)
        if self.sim.n > 1:
            rel = pos[:, :2] - pos[i, :2]
            d = np.linalg.norm(rel, axis=1)
            d[i] = np.inf
            j = int(np.argmin(d))
            neighbor = to_body(rel[j], yaw)
        else:
            neighbor = np.zeros(2)
        v = self.sim.velocities()[i]
        forward = math.cos(yaw) * v[0] + math.sin(yaw) * v[1]
        wz = float(self.sim.body_rates()[i, 2])
        return {
            "lidar": self._lidar[i].copy(),
            "goal": goal.astype(np.float32),
            "neighbor": neighbor.astype(np.float32),
            "velocity": np.array([forward, wz], dtype=np.float32),
        }

    def _info(self, i: int, uav_uav: bool, uav_world: bool) -> dict[str, Any]:
        return {
            "position": self.sim.positions()[i].copy(),
            "velocity": self.sim.velocities()[i].copy(),
            "yaw": float(self.sim.yaws()[i]),
            "collided": uav_uav or uav_world,
            "uav_uav": uav_uav,
            "uav_obstacle": uav_world,
            "mode": self.sim.mode(i),
        }
