"""A PettingZoo Parallel env over `Bench`: the paper's task, flown through the offboard path.

Each step holds every active agent's action [vx, wz] (eq. 6) for one policy period (0.1 s): the
bench streams it with the height PID's vz as MAVROS's body-frame setpoint into the emulated PX4
cascade, casts the LiDAR, runs the neighbour communication and counts collision events.

Agents: `uav0` ... `uav{n-1}`. An agent terminates when it arrives (‖p − g‖ < d_g) and is then
removed from `agents`; its vehicle hovers at the goal and keeps broadcasting. Collisions (eq. 9
events) are penalised with R_c and flagged in `infos` but do not terminate: UAVs fly on after a
collision, as in the paper's evaluation (ANC > 1). All agents truncate at `max_steps` or at the
scene's time limit. Reset: `Sim`'s reset state (airborne at the scene altitude, hovering).
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium
import numpy as np
from pettingzoo import ParallelEnv

from cacda_bench.errors import UserInputError
from cacda_bench.sim.bench import Bench, BenchConfig
from cacda_bench.sim.world import Sim
from cacda_bench.task.observation import ACTION_HIGH, ACTION_LOW, OBSERVATION_LAYOUT
from cacda_bench.task.reward import RewardConfig, check_clearance, check_proximity, reward_terms


def parallel_env(scene: str = "hover", **kwargs: Any) -> CacdaParallelEnv:
    """The paper's multi-UAV task in `scene` as a PettingZoo ParallelEnv (see CacdaParallelEnv)."""
    return CacdaParallelEnv(scene=scene, **kwargs)


class CacdaParallelEnv(ParallelEnv):
    """Args:
        scene: scene name, id or path. vehicle: asset override.
        config: the bench's configuration (timing, LiDAR, communication, positioning, height
            noise σ_h = 0.1 m as §4.1, height PID gains).
        max_steps: policy steps before truncation (default: the scene's time limit).
        params, params_file: PX4 parameter overrides / a QGroundControl `.params` file.
        reward: Table 1's values.
        render_mode: None only (PettingZoo's attribute; the bench renders through its logs).
    """

    metadata = {"name": "cacda_v1", "render_modes": []}

    def __init__(self, scene: str = "hover", *, vehicle: str | None = None,
                 config: BenchConfig | None = None, max_steps: int | None = None,
                 params: dict[str, float] | None = None, params_file: str | None = None,
                 reward: RewardConfig | None = None, render_mode: str | None = None):
        if render_mode is not None:
            raise UserInputError(f"render_mode {render_mode!r}: the bench has no render modes; its trials "
                                 "are watched through their logs (eval --log rerun / mcap, or "
                                 "record.RerunSink)")
        self.render_mode = render_mode
        self.bench = Bench(scene, config, vehicle=vehicle, params=params, params_file=params_file)
        cfg = self.bench.config
        limit = round(self.bench.scene.time_limit / cfg.timing.policy_dt)
        self.max_steps = limit if max_steps is None else max_steps
        if self.max_steps < 1:
            raise UserInputError(f"max_steps must be >= 1, got {max_steps}")
        self.reward_cfg = reward or RewardConfig()
        check_clearance(self.reward_cfg.d_c, self.reward_cfg.R_s, "reward d_c")
        check_proximity(self.reward_cfg.k_p, self.reward_cfg.d_p, self.reward_cfg.R_s, "reward k_p d_p")
        self.possible_agents = [f"uav{i}" for i in range(self.bench.n)]
        self.agents: list[str] = []
        self._obs_space = gymnasium.spaces.Dict({
            f.name: gymnasium.spaces.Box(f.low, f.high, f.shape, dtype=np.float32)
            for f in OBSERVATION_LAYOUT
        })
        self._act_space = gymnasium.spaces.Box(ACTION_LOW, ACTION_HIGH, dtype=np.float32)
        self._t = 0
        self._reset_once = False

    @property
    def sim(self) -> Sim:
        return self.bench.sim

    def observation_space(self, agent: str) -> gymnasium.spaces.Dict:
        self._check_agent(agent)
        return self._obs_space

    def action_space(self, agent: str) -> gymnasium.spaces.Box:
        self._check_agent(agent)
        return self._act_space

    def _check_agent(self, agent: str) -> None:
        if agent not in self.possible_agents:
            raise UserInputError(f"agent {agent!r} is not one of this scene's: "
                                 f"{', '.join(self.possible_agents)}")

    # ----------------------------------------------------------------------------- API
    def reset(self, seed: int | None = None, options: dict | None = None
              ) -> tuple[dict[str, dict[str, np.ndarray]], dict[str, dict[str, Any]]]:
        self.bench.reset(0 if seed is None else seed)
        self._reset_once = True
        self._t = 0
        self.agents = list(self.possible_agents)
        self._dist = self._goal_dist()
        self._dn = self._neighbor_dist()
        self._do = np.full(len(self.possible_agents), math.inf)  # the nearest obstacle one step before
        self._seen_events = 0
        obs = {a: self.bench.observation(i) for i, a in enumerate(self.possible_agents)}
        return obs, {a: self._info(i, False, False) for i, a in enumerate(self.possible_agents)}

    def step(self, actions: dict[str, np.ndarray]) -> tuple[dict, dict, dict, dict, dict]:
        b = self.bench
        if not self._reset_once:
            raise UserInputError("step() before reset(): call env.reset(seed=...) first")
        if not self.agents:
            raise UserInputError("step() after every agent is done (arrived or out of time): "
                                 "call env.reset()")
        act = b.actions.copy()
        for agent, a_in in actions.items():
            if agent not in self.agents:
                raise UserInputError(f"action for {agent!r}, which is not an active agent "
                                     f"(active: {', '.join(self.agents)})")
            try:
                a = np.asarray(a_in, dtype=np.float64).reshape(-1)
            except (TypeError, ValueError):
                raise UserInputError(f"action for {agent}: expected 2 finite numbers [vx, wz], "
                                     f"got {a_in!r}") from None
            if a.shape != (2,) or not np.all(np.isfinite(a)):
                raise UserInputError(f"action for {agent}: expected 2 finite numbers [vx, wz], got {a_in!r}")
            act[self.possible_agents.index(agent)] = np.clip(a, ACTION_LOW, ACTION_HIGH)
        b.step(act)
        self._t += 1
        new_events = b.monitor.events[self._seen_events:]
        self._seen_events = len(b.monitor.events)
        hit_uav: set[int] = set()
        hit_obstacle: set[int] = set()
        for e in new_events:
            if e.kind == "uav_uav":
                hit_uav |= {e.uav, e.other}
            elif e.kind == "uav_obstacle":
                hit_obstacle.add(e.uav)
        hit = hit_uav | hit_obstacle
        dist, dn = self._goal_dist(), self._neighbor_dist()
        obs, rew, term, trunc, info = {}, {}, {}, {}, {}
        out_of_time = self._t >= self.max_steps or b.time >= b.scene.time_limit - 1e-9
        # each UAV's nearest obstacle footprint, once per step
        do = (b.monitor.obstacle_distances(b.sim.positions()[:, :2], b.sim.dynamic_positions()).min(axis=1)
              if b.monitor.n_obs else np.full(b.n, math.inf))
        for agent in self.agents:
            i = self.possible_agents.index(agent)
            terms = reward_terms(self._dist[i], dist[i], self._dn[i], dn[i], float(do[i]),
                                 act[i, 1], self.reward_cfg, float(self._do[i]))
            if i in hit:
                terms["collision"] = self.reward_cfg.R_c
            obs[agent] = b.observation(i)
            rew[agent] = float(sum(terms.values()))
            term[agent] = bool(b.arrived[i])
            trunc[agent] = bool(out_of_time and not b.arrived[i])
            info[agent] = self._info(i, i in hit_uav, i in hit_obstacle)
            info[agent]["reward_terms"] = terms
        self._dist, self._dn, self._do = dist, dn, do
        self.agents = [a for a in self.agents if not (term[a] or trunc[a])]
        return obs, rew, term, trunc, info

    def render(self) -> None:
        return None

    def close(self) -> None:
        return None

    # ----------------------------------------------------------------------------- internals
    def _goal_dist(self) -> np.ndarray:
        return np.linalg.norm(self.bench.sim.positions()[:, :2] - self.bench.goals, axis=1)

    def _neighbor_dist(self) -> np.ndarray:
        p = self.bench.sim.positions()[:, :2]
        d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
        np.fill_diagonal(d, np.inf)
        return d.min(axis=1) if self.bench.n > 1 else np.full(1, np.inf)

    def _info(self, i: int, uav_uav: bool, uav_obstacle: bool) -> dict[str, Any]:
        """`collided`, `uav_uav`, `uav_obstacle`: an eq. 9 event began during this step."""
        sim = self.bench.sim
        uu, uw = sim.contacts()
        return {
            "position": sim.positions()[i].copy(),
            "velocity": sim.velocities()[i].copy(),
            "yaw": float(sim.yaws()[i]),
            "collided": uav_uav or uav_obstacle,
            "uav_uav": uav_uav,
            "uav_obstacle": uav_obstacle,
            "contact_uav": bool(uu[i]),
            "contact_world": bool(uw[i]),
            "arrived": bool(self.bench.arrived[i]),
            "mode": sim.mode(i),
        }
