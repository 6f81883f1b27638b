"""Sim2D: the environments' state, resets, the layouts drawn at each reset, respawns, steps and
observations."""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from cacda_bench.errors import UserInputError
from cacda_bench.model.geometry import FootprintSet
from cacda_bench.model.scene import SceneSpec, load_scene
from cacda_bench.sensors.lidar import policy_beam_angles
from cacda_bench.task.observation import (
    LIDAR_FRAMES,
    LIDAR_RANGE,
    check_comm_range,
    check_goal_floor,
    floor_goal,
    saturate_neighbor,
)
from cacda_bench.task.reward import (
    check_clearance,
    check_proximity,
)
from cacda_bench.train.obstacles import MAX_VERTS, EnvObstacles, Movers, bounds, centres
from cacda_bench.train.sim2d.config import (
    ABSENT,
    ACTIVE,
    ARRIVED,
    COLLIDED,
    GOAL_OBSTACLE_DIST,
    GOAL_OBSTACLE_DRAWS,
    GOAL_OBSTACLE_SPREAD,
    GOAL_START_DIST,
    GOAL_START_DRAWS,
    GOAL_START_SPACING,
    LAYOUT_CLEARANCE,
    LAYOUT_DRAWS,
    MOTIONS,
    PARK,
    RESPAWN_CLEAR,
    SCATTER_DRAWS,
    SCATTER_REACH,
    VISIBILITIES,
    G,
    Sim2DConfig,
    check_goal_obstacles,
    check_goal_starts,
    check_moving,
    check_scatter,
    check_shift,
    check_uavs,
)
from cacda_bench.train.sim2d.kinematics import _step
from cacda_bench.train.sim2d.lidar import _squares, cast


class Sim2D:
    """`n_envs` copies of a scene's UAVs. Arrays are (E, N, ...) and public for the trainer."""

    def __init__(self, config: Sim2DConfig | None = None, scene: SceneSpec | None = None):
        self.config = cfg = config or Sim2DConfig()
        if cfg.motion not in MOTIONS:
            raise UserInputError(f"motion model {cfg.motion!r}: choose one of {', '.join(MOTIONS)}")
        if cfg.visibility not in VISIBILITIES:
            raise UserInputError(f"visibility model {cfg.visibility!r}: choose one of "
                                 f"{', '.join(VISIBILITIES)}")
        self.scene = scene or load_scene(cfg.scene)
        check_moving(cfg.moving_obstacles, "moving obstacles")
        check_goal_obstacles(cfg.goal_obstacles, cfg.random_obstacles, "goal obstacles")
        check_scatter(cfg.scatter_obstacles, cfg.random_obstacles, "scattered obstacles")
        check_goal_starts(cfg.goal_starts, "goal starts")
        check_comm_range(cfg.comm_range, "communication range")
        check_goal_floor(cfg.goal_floor, "goal floor")
        lo, hi = cfg.scale
        if not 0.0 < lo <= hi:
            raise UserInputError(f"scale {lo} {hi}: expected 0 < LO <= HI")
        self.scaled = (lo, hi) != (1.0, 1.0)
        if self.scaled and self.scene.obstacles:
            raise UserInputError(f"scale {lo} {hi}: {self.scene.id} has obstacles; the scene is scaled "
                                 "only without them")
        check_shift(cfg.shift, "shift")
        if cfg.random_obstacles and not self.scene.obstacles:
            raise UserInputError(f"random obstacles: {self.scene.id} has no obstacles to redraw")
        self.E, self.N = cfg.n_envs, self.scene.n_uavs
        check_uavs(cfg.uavs, self.N, f"{self.scene.id}: uavs")
        # the subsets' range, where some UAVs may sit an episode out
        self.subset = cfg.uavs if cfg.uavs is not None and cfg.uavs[0] < self.N else None
        self.footprints = fs = FootprintSet([o.shape for o in self.scene.obstacles])
        self.kind, self.circ, self.verts, self.start = fs.kind, fs.circ, fs.verts, fs.start
        # what the kernels fly: each environment's own footprints (a copy of the scene's when fixed);
        # the scene's own stay in kind/circ/verts/start/bound
        K = cfg.goal_obstacles  # slots fs.size.. (absent discs until drawn), between the field and movers
        slots = MAX_VERTS * (fs.size + K) if cfg.random_obstacles else 0
        try:
            self.movers = Movers.of_scene(self.scene.dynamic_obstacles, cfg.moving_obstacles, cfg.n_envs,
                                          first=fs.size + K)
        except ValueError as exc:
            raise UserInputError(f"{self.scene.id}: {exc}") from None
        self.obstacles = EnvObstacles.fixed(fs, cfg.n_envs, slots, movers=K + self.movers.size)
        self.obstacle_centres = centres(fs)
        self.bound = bounds(fs)
        if self.verts.shape[0] == 0:
            self.verts = np.zeros((1, 2))
        self.angles = policy_beam_angles()
        self.goals = np.array([u.goal for u in self.scene.uavs])
        self.starts = np.array([u.start for u in self.scene.uavs])
        self.start_yaw = np.array([u.yaw for u in self.scene.uavs])
        r = cfg.reward
        check_clearance(r.d_c, r.R_s, "clearance")
        check_proximity(r.k_p, r.d_p, r.R_s, "proximity")
        self.rew_cfg = np.array([r.R_d, r.d_g, r.k_g, r.R_c, r.R_s, r.k_w, r.w_m, r.d_e, r.d_c, r.k_p, r.d_p])
        self.a_v = 1.0 - math.exp(-cfg.dt / cfg.tau_v)
        self.a_w = 1.0 - math.exp(-cfg.dt / cfg.tau_w)
        rm = cfg.ring
        # full visibility: an unbounded hull, so every crossed square is seen (the altitudes stay 0)
        half_h = rm.hull_half_height if cfg.visibility == "ring" else math.inf
        self.ring_cfg = np.array([rm.ring_height, half_h, rm.alpha / G, rm.beta / G])
        self.rng = np.random.default_rng(cfg.seed)
        self.scale_rng = np.random.default_rng([cfg.seed, 1])  # its own stream: scale (1, 1) draws none
        self.rotate_rng = np.random.default_rng([cfg.seed, 2])  # likewise: rotate=False draws none
        self.shift_rng = np.random.default_rng([cfg.seed, 3])  # likewise: shift=0 draws none
        self.obstacle_rng = np.random.default_rng([cfg.seed, 4])  # likewise: a fixed field draws none
        self.mover_rng = np.random.default_rng([cfg.seed, 5])  # likewise: no random movers, no draws
        self.uav_rng = np.random.default_rng([cfg.seed, 6])  # likewise: every UAV flying draws none
        self.goal_obstacle_rng = np.random.default_rng([cfg.seed, 7])  # likewise: none asked, none drawn
        self.goal_start_rng = np.random.default_rng([cfg.seed, 8])  # likewise: goal_starts 0 draws none
        E, N = self.E, self.N
        self.env_goals = np.broadcast_to(self.goals, (E, N, 2)).copy()  # this episode's goals per env
        self.env_starts = np.broadcast_to(self.starts, (E, N, 2)).copy()  # and starts (respawn)
        self.env_start_yaw = np.broadcast_to(self.start_yaw, (E, N)).copy()
        self.alt = np.zeros((E, N))  # altitude error now and one policy step before (visibility="ring")
        self.alt_prev = np.zeros((E, N))
        self.slope = np.zeros((E, N, 2))  # each ring's tilt as the slope of its plane
        self.pos = np.zeros((E, N, 2))
        self.yaw = np.zeros((E, N))
        self.vel = np.zeros((E, N, 2))
        self.vxy = np.zeros((E, N, 2))
        self.status = np.zeros((E, N), dtype=np.int64)
        self.prev_dist = np.zeros((E, N))
        self.prev_dn = np.zeros((E, N))
        self.prev_do = np.full((E, N), np.inf)  # the nearest obstacle's distance one step before
        self.t = np.zeros(E, dtype=np.int64)
        self.lidar = np.full((E, N, LIDAR_FRAMES, len(self.angles)), LIDAR_RANGE)
        self.terms = np.zeros((E, N, 3))
        self.episodes = 0  # finished UAV episodes (arrived, collided or truncated)
        self.collision_steps = 0  # agent-steps that drew R_c
        for e in range(E):
            self.reset_env(e)

    def reset_env(self, e: int) -> None:
        if self.scaled:
            k = self.scale_rng.uniform(*self.config.scale)
            starts, self.env_goals[e] = k * self.starts, k * self.goals
        else:
            starts, self.env_goals[e] = self.starts, self.goals
        yaw = self.start_yaw
        if self.config.layout.redrawn:
            starts, self.env_goals[e], th = self._moved_layout(e, starts, self.env_goals[e])
            yaw = self.start_yaw + th
        if self.config.goal_starts > 0.0:
            starts, yaw = self._goal_starts(e, starts, self.env_goals[e], yaw)
        self.pos[e] = starts
        self.yaw[e] = yaw
        self.env_starts[e] = starts
        self.env_start_yaw[e] = yaw
        self.vel[e] = 0.0
        self.vxy[e] = 0.0
        self.status[e] = ACTIVE
        if self.subset is not None:
            lo, hi = self.subset
            out = self.uav_rng.permutation(self.N)[int(self.uav_rng.integers(lo, hi + 1)):]
            self.status[e, out] = ABSENT
            self.pos[e, out, 0] = PARK + 3.0 * out  # where a collided UAV waits
            self.pos[e, out, 1] = PARK
        self.t[e] = 0
        if self.movers.size:  # the random movers drawn anew (the scene's stay), all placed at t = 0
            self.movers.draw(e, starts, self.mover_rng, LAYOUT_CLEARANCE)
            self.movers.place(self.obstacles, self.t * self.config.dt)
        self.prev_dist[e] = np.hypot(*(starts - self.env_goals[e]).T)
        self.prev_dn[e] = self._nearest(e)  # from the starts, the absent UAVs parked
        self.prev_do[e] = np.inf  # the clearance shaping starts at the first step's distance
        ring = self.config.visibility == "ring"
        if ring:  # hovering at the start: level rings, altitudes from the AR(2)'s stationary law
            std, r1 = self.config.ring.stationary()
            self.alt[e] = self.rng.normal(0.0, std, self.N)
            self.alt_prev[e] = r1 * self.alt[e] + self.rng.normal(0.0, std * math.sqrt(1 - r1 * r1), self.N)
            self.slope[e] = 0.0
        if self.config.lidar:
            self._first_scans(e, range(self.N))

    def _first_scans(self, e: int, uavs: Iterable[int]) -> None:
        """The scan of each of `uavs` in environment e, level, repeated over its stack (Long et al.)."""
        sq = np.empty((self.N, 4, 2))
        _squares(self.pos[e], self.yaw[e], sq)
        buf = np.empty(len(self.angles))
        ob = self.obstacles
        for i in uavs:
            cast(self.pos[e, i, 0], self.pos[e, i, 1], self.yaw[e, i], self.angles, LIDAR_RANGE,
                 ob.kind[e], ob.circ[e], ob.verts[e], ob.start[e], ob.bound[e], sq, i, buf, self.alt[e],
                 self.alt[e, i] + self.ring_cfg[0], 0.0, 0.0, self.ring_cfg[1])
            self.lidar[e, i] = buf

    def _nearest(self, e: int) -> np.ndarray:
        """(N,) each UAV's distance to the nearest other UAV of environment e (parked ones far off)."""
        p = self.pos[e]
        d = np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])
        np.fill_diagonal(d, np.inf)
        return d.min(axis=1)

    def respawn(self) -> np.ndarray:
        """Dense fields (`respawn`): every UAV that arrived or collided is parked out of sight, and flies
        again from its episode's start with its goal, at rest, once that start is RESPAWN_CLEAR from
        every flying UAV (in UAV order, each respawned one counting for the next). The flyers' last
        neighbour distance is then taken anew, so eq. 9's approach term sees their own motion only.
        Environments at the step cap are left to their reset. Returns (E, N) who flew again."""
        out = np.zeros((self.E, self.N), dtype=bool)
        if not self.config.respawn:
            return out
        waiting = (self.status == ARRIVED) | (self.status == COLLIDED)
        waiting[self.truncated()] = False
        for e in map(int, np.flatnonzero(waiting.any(axis=1))):
            for i in np.flatnonzero(waiting[e]):
                if self.pos[e, i, 0] < PARK:  # an arrival waits out of sight, as a collision does
                    self.pos[e, i] = (PARK + 3.0 * i, PARK)
                fly = self.status[e] == ACTIVE
                s = self.env_starts[e, i]
                if fly.any() and np.hypot(*(self.pos[e, fly] - s).T).min() < RESPAWN_CLEAR:
                    continue
                self.pos[e, i] = s
                self.yaw[e, i] = self.env_start_yaw[e, i]
                self.vel[e, i] = 0.0
                self.vxy[e, i] = 0.0
                self.slope[e, i] = 0.0
                self.status[e, i] = ACTIVE
                self.prev_dist[e, i] = float(np.hypot(*(s - self.env_goals[e, i])))
                self.prev_do[e, i] = np.inf
                out[e, i] = True
            if out[e].any():
                if self.config.lidar:
                    self._first_scans(e, np.flatnonzero(out[e]))
                fly = self.status[e] == ACTIVE
                self.prev_dn[e, fly] = self._nearest(e)[fly]
        return out

    def _moved_layout(self, e: int, starts: np.ndarray,
                      goals: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """The starts and goals turned (`rotate`) and shifted (`shift`), and environment e's obstacle
        field redrawn (`random_obstacles`), by one draw that keeps every start and goal
        LAYOUT_CLEARANCE from every obstacle; and the angle turned."""
        cfg = self.config
        for _ in range(LAYOUT_DRAWS):
            if cfg.random_obstacles and not cfg.scatter_obstacles:
                self.obstacles.draw(e, self.obstacle_centres, self.obstacle_rng)
            th = self.rotate_rng.uniform(0.0, 2.0 * math.pi) if cfg.rotate else 0.0
            d = np.zeros(2)
            if cfg.shift > 0.0:  # uniform in the disc
                r = cfg.shift * math.sqrt(self.shift_rng.uniform())
                phi = self.shift_rng.uniform(0.0, 2 * math.pi)
                d = r * np.array([math.cos(phi), math.sin(phi)])
            rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
            s, g = starts @ rot.T + d, goals @ rot.T + d
            ends = np.vstack([s, g])
            n_field = self.footprints.size
            # a scattered field keeps the clearance obstacle by obstacle as it is drawn
            clear = (self._scatter(e, g, ends) if cfg.scatter_obstacles
                     else self.obstacles.distances(e, ends, n_field).min() >= LAYOUT_CLEARANCE)
            if not clear:
                continue
            if not cfg.goal_obstacles:
                return s, g, th
            for _ in range(GOAL_OBSTACLE_DRAWS):
                self.obstacles.draw(e, self._goal_obstacle_centres(s, g), self.goal_obstacle_rng,
                                    first=n_field, drop=False)
                if self.obstacles.distances(e, ends, self.movers.first).min() >= LAYOUT_CLEARANCE:
                    return s, g, th
        raise UserInputError(f"{self.scene.id}: no turn/shift (shift {cfg.shift} m) or obstacle field in "
                             f"{LAYOUT_DRAWS} draws keeps every start and goal {LAYOUT_CLEARANCE} m from "
                             "the obstacles")

    def _goal_starts(self, e: int, starts: np.ndarray, goals: np.ndarray,
                     yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The starts and headings with each UAV's start moved, with probability goal_starts, to
        GOAL_START_DIST from its goal at a uniform bearing and a uniform heading; a place within
        LAYOUT_CLEARANCE of an obstacle or GOAL_START_SPACING of another start or goal is drawn again,
        up to GOAL_START_DRAWS times, and then the UAV keeps its start."""
        rng = self.goal_start_rng
        starts, yaw = starts.copy(), np.array(yaw, dtype=float)
        moved = rng.uniform(size=self.N) < self.config.goal_starts
        for i in np.flatnonzero(moved):
            others = np.vstack([np.delete(starts, i, axis=0), np.delete(goals, i, axis=0)])
            for _ in range(GOAL_START_DRAWS):
                r, phi = rng.uniform(*GOAL_START_DIST), rng.uniform(0.0, 2.0 * math.pi)
                at = goals[i] + r * np.array([math.cos(phi), math.sin(phi)])
                if (np.hypot(*(others - at).T).min() >= GOAL_START_SPACING and
                        self.obstacles.distances(e, at[None], self.movers.first).min() >= LAYOUT_CLEARANCE):
                    starts[i], yaw[i] = at, rng.uniform(-math.pi, math.pi)
                    break
        return starts, yaw

    def _scatter(self, e: int, goals: np.ndarray, ends: np.ndarray) -> bool:
        """Environment e's field obstacles drawn one by one (random_obstacles' shapes, each left out by
        DROP_SHARE) about places uniform in the disc of SCATTER_REACH times the goals' mean distance from
        their centre, each redrawn up to SCATTER_DRAWS times while within LAYOUT_CLEARANCE of a start or
        goal (`ends`). False where one stayed too close: the caller draws the layout again."""
        rng = self.obstacle_rng
        centre = goals.mean(axis=0)
        reach = SCATTER_REACH * float(np.mean(np.hypot(*(goals - centre).T)))
        for k in range(self.footprints.size):
            for _ in range(SCATTER_DRAWS):
                rho, phi = reach * math.sqrt(rng.uniform()), rng.uniform(0.0, 2.0 * math.pi)
                at = centre + rho * np.array([math.cos(phi), math.sin(phi)])
                self.obstacles.draw(e, at[None], rng, first=k)
                if self.obstacles.distances(e, ends, k + 1).min() >= LAYOUT_CLEARANCE:
                    break
            else:
                return False
        return True

    def _goal_obstacle_centres(self, starts: np.ndarray, goals: np.ndarray) -> np.ndarray:
        """(goal_obstacles, 2) m: each 2-6 m from a random UAV's goal, within 45 deg of the way back."""
        rng = self.goal_obstacle_rng
        out = np.empty((self.config.goal_obstacles, 2))
        for k in range(out.shape[0]):
            i = int(rng.integers(self.N))
            back = starts[i] - goals[i]
            a = math.atan2(back[1], back[0]) + rng.uniform(-GOAL_OBSTACLE_SPREAD, GOAL_OBSTACLE_SPREAD)
            out[k] = goals[i] + rng.uniform(*GOAL_OBSTACLE_DIST) * np.array([math.cos(a), math.sin(a)])
        return out

    def step(self, actions: np.ndarray) -> np.ndarray:
        """Advance every environment by one policy step with actions (E, N, 2) (clipped to
        eq. 6's box). Returns the status before the step (E, N): who acted."""
        acted = self.status == ACTIVE
        act = np.clip(actions, [0.0, -1.0], [1.0, 1.0])
        ring = self.config.visibility == "ring"
        if ring:
            rm = self.config.ring
            new = rm.phi1 * self.alt + rm.phi2 * self.alt_prev + self.rng.normal(0.0, rm.innovation_std,
                                                                                 self.alt.shape)
            self.alt_prev[...] = self.alt
            self.alt[...] = new
            self.slope[...] = self.rng.normal(0.0, rm.tilt_noise, self.slope.shape)
        if self.movers.size:  # where the moving obstacles are when the UAVs have moved
            self.movers.place(self.obstacles, (self.t + 1) * self.config.dt)
        _step(self.pos, self.yaw, self.vel, self.status, act, self.env_goals, self.prev_dist,
              self.prev_dn, self.prev_do, self.lidar, self.config.lidar, self.angles, LIDAR_RANGE,
              self.obstacles.kind,
              self.obstacles.circ, self.obstacles.verts, self.obstacles.start, self.obstacles.bound,
              self.config.dt, self.a_v, self.a_w,
              self.rew_cfg, self.terms, self.config.collision_terminal,
              self.config.motion == "world_lag", self.vxy, ring, self.alt, self.slope, self.ring_cfg)
        self.collision_steps += int(np.sum(acted & (self.terms[:, :, 1] == self.rew_cfg[3])))
        self.t += 1
        self.episodes += int(np.sum(acted & (self.status != ACTIVE)))
        return acted

    def truncated(self) -> np.ndarray:
        """(E,) environments at the step cap."""
        return self.t >= self.config.max_steps

    def finished(self) -> np.ndarray:
        """(E,) environments where every UAV has finished, or at the step cap."""
        return np.all(self.status != ACTIVE, axis=1) | self.truncated()

    def observation(self) -> dict[str, np.ndarray]:
        """Eq. 5 for every UAV: lidar (E, N, 3, 512), goal/neighbor/velocity (E, N, 2)."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        g = self.env_goals - self.pos
        goal = np.stack([c * g[..., 0] + s * g[..., 1], -s * g[..., 0] + c * g[..., 1]], axis=-1)
        rel = self.pos[:, None, :, :] - self.pos[:, :, None, :]  # [e, i, j] = p_j - p_i
        d = np.hypot(rel[..., 0], rel[..., 1])
        idx = np.arange(self.N)
        d[:, idx, idx] = np.inf
        # a parked UAV (collided, or waiting to respawn, or absent) broadcasts nothing; with no other
        # UAV in the field the neighbour reads (0, 0), as the bench's link with no message
        d[np.broadcast_to((self.pos[:, None, :, 0] >= PARK), d.shape)] = np.inf
        if self.N > 1 and self.config.comm:
            j = np.argmin(d, axis=2)
            near = np.take_along_axis(rel, j[..., None, None], axis=2)[:, :, 0, :]
            near[~np.isfinite(np.take_along_axis(d, j[..., None], axis=2)[..., 0])] = 0.0
            neighbor = saturate_neighbor(np.stack([c * near[..., 0] + s * near[..., 1],
                                                   -s * near[..., 0] + c * near[..., 1]], axis=-1),
                                         self.config.comm_range)
        else:
            neighbor = np.zeros_like(goal)
        return {
            "lidar": self.lidar.astype(np.float32),
            "goal": floor_goal(goal.astype(np.float32), self.config.goal_floor),
            "neighbor": neighbor.astype(np.float32),
            "velocity": self.vel.astype(np.float32),
        }

    def state_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k).copy() for k in
                ("pos", "yaw", "vel", "vxy", "status", "prev_dist", "prev_dn", "prev_do", "t", "lidar", "alt",
                 "alt_prev", "slope", "env_goals", "env_starts",
                 "env_start_yaw")} | {"episodes": self.episodes,
                                                       "rng": self.rng.bit_generator.state,
                                                       "scale_rng": self.scale_rng.bit_generator.state,
                                                       "rotate_rng": self.rotate_rng.bit_generator.state,
                                                       "shift_rng": self.shift_rng.bit_generator.state,
                                                       "obstacle_rng": self.obstacle_rng.bit_generator.state,
                                                       "mover_rng": self.mover_rng.bit_generator.state,
                                                       "uav_rng": self.uav_rng.bit_generator.state,
                                                       "goal_obstacle_rng":
                                                           self.goal_obstacle_rng.bit_generator.state,
                                                       "goal_start_rng":
                                                           self.goal_start_rng.bit_generator.state,
                                                       **self.obstacles.state_dict(),
                                                       **self.movers.state_dict()}

    def load_state_dict(self, d: dict) -> None:
        """The state `state_dict` wrote (learner version 2 checkpoints hold every key)."""
        for k in ("pos", "yaw", "vel", "vxy", "status", "prev_dist", "prev_dn", "prev_do", "t", "lidar",
                  "alt", "alt_prev", "slope", "env_goals", "env_starts", "env_start_yaw"):
            getattr(self, k)[...] = d[k]
        self.episodes = int(d["episodes"])
        for k in ("rng", "scale_rng", "rotate_rng", "shift_rng", "obstacle_rng", "mover_rng", "uav_rng",
                  "goal_obstacle_rng", "goal_start_rng"):
            getattr(self, k).bit_generator.state = d[k]
        self.obstacles.load_state_dict(d)
        self.movers.load_state_dict(d)
