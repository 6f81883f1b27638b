"""NH-ORCA: the paper's baseline (ORCA on an effective point) and the tracking-polygon variant.

`nh-orca`, the paper's (§4.1, footnote 4: dongfangliu/NH-ORCA-python, `python/turtlebot.py` and
`python/multiTurtleSim.py`; Snape et al., IROS 2010). RVO2's ORCA runs on each UAV's *effective
point* p_e = p + D (cos h, sin h), a point D ahead of its centre, with radius r + D (a disc that
holds the UAV's own R_s disc); the holonomic velocity u chosen for p_e is turned into the unicycle
command by feedback linearisation, exactly invertible for D > 0:

    v = u . (cos h, sin h),    w = u . (-sin h, cos h) / D,

then clipped to the action box v in [0, v_max], |w| <= w_max (the reference clips the same way).
The reference writes the map through a differential drive's wheel speeds with a wheel base L;
L cancels in it, so a multirotor needs none. The effective point's current velocity is measured,
not assumed: v_e = v_world + D w_z (-sin h, cos h), exact for a rigid body (the reference derives
it from odometry's (v, w), which assumes no side-slip a multirotor has). The preferred velocity
is the reference's: toward the goal from p_e at v_max, scaled down linearly within 1 m.
Neighbours: the other UAVs' effective points (reciprocal, responsibility 1/2; a UAV that has
arrived and hovers does not respond: responsibility 1). Obstacles, which the reference never
uses: polygons as RVO2's polygon obstacles, circles as non-responding agents at rest (both hard),
the moving obstacle as a non-responding agent with its velocity (soft: it can make v = 0
infeasible). Parameters: the paper's 5 m, 5 neighbours, 3 s; the rest ours (`NhOrcaConfig`,
documented in experiments/nh_orca/README.md with the measurements that chose them).

Reference quirk not reproduced: multiTurtleSim.step calls `simulator.step()` inside its per-robot
loop, so RVO2 integrates the whole crowd N times per control period and robot i's command comes
from a state advanced N - 1 - i extra steps (an indentation slip: the loop's other lines read one
robot each). Here every UAV's velocity comes from the same measured state, as RVO2 is meant to run.

`nh-orca-tracking` (Alonso-Mora et al. 2010, ../shared/reference/orca_ppo.md §1): the holonomic
velocity is restricted to P_AHV, the polygon of velocities a tracking controller follows with
error <= E (hard lines, first), radii enlarged by E, and mapped to (v, w) by that controller.
Symmetry breaking in both (ours, on by default): with a neighbour nearer than
`bias_distance` the preferred velocity turns by `bias_angle` (right).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
from numba import njit

from cacda_bench.errors import UserInputError
from cacda_bench.model.scene import SceneSpec
from cacda_bench.policies.rvo import neighbors_of, obstacle_lines, orca_line, polygons, solve

ORCA_METHODS = ("nh-orca", "nh-orca-tracking")
BIAS_RULES = ("off", "near", "course")


def _check(cfg: object, positive: tuple[str, ...], non_negative: tuple[str, ...] = ()) -> None:
    """UserInputError naming the first parameter out of range."""
    name = type(cfg).__name__
    for k in positive:
        v = getattr(cfg, k)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise UserInputError(f"{name}.{k} must be a finite number > 0, got {v!r}")
    for k in non_negative:
        v = getattr(cfg, k)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
            raise UserInputError(f"{name}.{k} must be a finite number >= 0, got {v!r}")


@dataclass(frozen=True)
class NhOrcaConfig:
    """The paper's NH-ORCA (§4.1) and, where it is silent, ours."""

    neighbor_dist: float = 5.0  # m, paper
    max_neighbors: int = 5  # paper
    time_horizon: float = 3.0  # s, paper
    time_horizon_obst: float = 3.0  # s, the paper's one horizon
    radius: float = 0.5  # m, R_s (the collision distance of the metrics)
    effective_distance: float = 0.15  # m, D (ours, chosen in experiments/nh_orca/)
    margin: float = 0.1  # m, added to r + D for the cascade's tracking error (ours, chosen there)
    v_max: float = 1.0  # m/s, the action box's (the learned methods' too)
    w_max: float = 1.0  # rad/s
    slow_distance: float = 1.0  # m, the reference's: preferred speed v_max * dist / 1 m within it
    # symmetry breaking (ours, chosen in experiments/nh_orca/): the preferred velocity turns by
    # bias_angle while "near": the nearest neighbour is within bias_distance; "course": that, or a
    # neighbour is on a collision course (its discs meet within time_horizon at the current
    # relative velocity); "off": never
    bias: str = "course"
    bias_distance: float = 3.0  # m
    bias_angle: float = math.radians(-30.0)

    def __post_init__(self) -> None:
        _check(self, ("neighbor_dist", "max_neighbors", "time_horizon", "time_horizon_obst",
                      "effective_distance", "v_max", "w_max", "slow_distance"),
               ("radius", "margin", "bias_distance"))
        if self.bias not in BIAS_RULES:
            raise UserInputError(f"NhOrcaConfig.bias must be one of {', '.join(BIAS_RULES)}, "
                                 f"got {self.bias!r}")
        if int(self.max_neighbors) != self.max_neighbors:
            raise UserInputError(f"NhOrcaConfig.max_neighbors must be a whole number, "
                                 f"got {self.max_neighbors!r}")


@dataclass(frozen=True)
class TrackingConfig:
    """The tracking-polygon NH-ORCA's settings (`nh-orca-tracking`)."""

    neighbor_dist: float = 5.0  # m
    max_neighbors: int = 5
    time_horizon: float = 3.0  # s
    time_horizon_obst: float = 3.0  # s
    radius: float = 0.5  # m, R_s as for the learned methods
    v_max: float = 1.0  # m/s
    w_max: float = 1.0  # rad/s
    time_to_holo: float = 0.5  # s, T of the tracking controller
    tracking_error: float = 0.1  # m, E
    polygon_samples: int = 32
    symmetry_breaking: bool = True
    bias_distance: float = 3.0  # m
    bias_angle: float = math.radians(-30.0)

    def __post_init__(self) -> None:
        _check(self, ("neighbor_dist", "max_neighbors", "time_horizon", "time_horizon_obst", "v_max",
                      "w_max", "time_to_holo", "tracking_error", "polygon_samples"),
               ("radius", "bias_distance"))
        if self.polygon_samples < 3:
            raise UserInputError(f"TrackingConfig.polygon_samples must be >= 3, got {self.polygon_samples!r}")


# ------------------------------------------------------------------------- the paper's NH-ORCA
@njit(cache=True)
def _circle_lines(p: np.ndarray, v: np.ndarray, r: float, circ: np.ndarray, tau_o: float, v_max: float,
                  dt: float, lines: np.ndarray, m: int) -> int:
    """ORCA lines of the static circles (k, 3) within reach of the agent (p, v, r) in tau_o, written from
    lines[m]; the next free row."""
    zero = np.zeros(2)
    for k in range(circ.shape[0]):
        c = circ[k]
        if math.hypot(c[0] - p[0], c[1] - p[1]) - c[2] < tau_o * v_max + r:
            orca_line(p, v, r, c[0:2], zero, c[2], tau_o, dt, 1.0, lines[m])
            m += 1
    return m


@njit(cache=True)
def _mover_lines(p: np.ndarray, v: np.ndarray, r: float, dyn: np.ndarray, nd: float, tau: float,
                 dt: float, lines: np.ndarray, m: int) -> int:
    """ORCA lines of the moving circles (q, 5: x, y, vx, vy, r) within the neighbour distance nd, as
    non-responding agents, written from lines[m]; the next free row."""
    for k in range(dyn.shape[0]):
        c = dyn[k]
        if math.hypot(c[0] - p[0], c[1] - p[1]) < nd + c[4]:
            orca_line(p, v, r, c[0:2], c[2:4], c[4], tau, dt, 1.0, lines[m])
            m += 1
    return m


@njit(cache=True)
def nh_orca_effective(pos: np.ndarray, heading: np.ndarray, vel: np.ndarray, yaw_rate: np.ndarray,
                      goals: np.ndarray, active: np.ndarray, circ: np.ndarray, point: np.ndarray,
                      nxt: np.ndarray, prv: np.ndarray, direc: np.ndarray, convex: np.ndarray,
                      dyn: np.ndarray, params: np.ndarray, max_neighbors: int, bias: int,
                      out: np.ndarray, stats: np.ndarray) -> None:
    """[v, w] for every active UAV (module docstring).

    pos, vel (n, 2) world m, m/s; heading, yaw_rate (n,); goals (n, 2); circ (k, 3) static circles
    (x, y, r); point..convex: polygons (rvo.Polygons); dyn (q, 5) moving circles (x, y, vx, vy, r);
    params: neighbor_dist, tau, tau_obst, radius, D, margin, v_max, w_max, dt, slow_distance,
    bias_distance, bias_angle; bias: the index of NhOrcaConfig.bias in BIAS_RULES.
    stats += [LP3 fallbacks, commands clipped]."""
    nd, tau, tau_o, radius, D, margin, v_max, w_max, dt, slow, bias_d, bias_a = (
        params[0], params[1], params[2], params[3], params[4], params[5], params[6], params[7],
        params[8], params[9], params[10], params[11])
    n = pos.shape[0]
    R = radius + D + margin
    pe = np.empty((n, 2))
    ve = np.empty((n, 2))
    for i in range(n):
        c, s = math.cos(heading[i]), math.sin(heading[i])
        pe[i, 0], pe[i, 1] = pos[i, 0] + D * c, pos[i, 1] + D * s
        ve[i, 0], ve[i, 1] = vel[i, 0] - D * yaw_rate[i] * s, vel[i, 1] + D * yaw_rate[i] * c
    lines = np.empty((point.shape[0] + circ.shape[0] + max_neighbors + dyn.shape[0] + 1, 4))
    res = np.empty(2)
    pref = np.empty(2)
    for i in range(n):
        if not active[i]:
            out[i, 0], out[i, 1] = 0.0, 0.0
            continue
        m = obstacle_lines(pe[i], ve[i], R, tau_o, v_max, point, nxt, prv, direc, convex, lines, 0)
        m = _circle_lines(pe[i], ve[i], R, circ, tau_o, v_max, dt, lines, m)
        n_obst = m
        nb = neighbors_of(pe, i, nd, max_neighbors)
        for k in range(nb.shape[0]):
            j = nb[k]
            orca_line(pe[i], ve[i], R, pe[j], ve[j], R, tau, dt, 0.5 if active[j] else 1.0, lines[m])
            m += 1
        m = _mover_lines(pe[i], ve[i], R, dyn, nd, tau, dt, lines, m)
        gx, gy = goals[i, 0] - pe[i, 0], goals[i, 1] - pe[i, 1]
        g = math.hypot(gx, gy)
        scale = v_max / g if g > slow else v_max / slow
        gx, gy = gx * scale, gy * scale
        turn = bias > 0 and nb.shape[0] > 0 and \
            math.hypot(pe[nb[0], 0] - pe[i, 0], pe[nb[0], 1] - pe[i, 1]) < bias_d
        if bias == 2 and not turn:
            for k in range(nb.shape[0]):
                j = nb[k]
                px, py = pe[j, 0] - pe[i, 0], pe[j, 1] - pe[i, 1]
                wx, wy = ve[i, 0] - ve[j, 0], ve[i, 1] - ve[j, 1]
                a = wx * wx + wy * wy
                b = px * wx + py * wy
                disc = b * b - a * (px * px + py * py - 4.0 * R * R)
                if a > 1e-12 and b > 0.0 and disc > 0.0 and (b - math.sqrt(disc)) / a < tau:
                    turn = True
                    break
        if turn:
            c, s = math.cos(bias_a), math.sin(bias_a)
            gx, gy = c * gx - s * gy, s * gx + c * gy
        pref[0], pref[1] = gx, gy
        stats[0] += solve(lines, m, n_obst, v_max, pref, res)
        c, s = math.cos(heading[i]), math.sin(heading[i])
        v = res[0] * c + res[1] * s
        w = (-res[0] * s + res[1] * c) / D
        if v < 0.0 or v > v_max or abs(w) > w_max:
            stats[1] += 1
        out[i, 0] = min(max(v, 0.0), v_max)
        out[i, 1] = min(max(w, -w_max), w_max)


# ------------------------------------------------------------------ the tracking-polygon variant
@njit(cache=True)
def max_tracking_speed(theta: float, T: float, E: float, v_max: float, w_max: float) -> float:
    """V_H^max(θ) = min(v_max, E / (T_θ |sin(θ/2)|)), T_θ = max(T, |θ|/w_max)."""
    t_theta = max(T, abs(theta) / w_max)
    s = abs(math.sin(theta / 2.0))
    if s < 1e-12:
        return v_max
    return min(v_max, E / (t_theta * s))


@njit(cache=True)
def ahv_lines(heading: float, T: float, E: float, v_max: float, w_max: float, samples: int,
              out: np.ndarray) -> int:
    """P_AHV's edges as lines, counter-clockwise (interior on the left). Returns the count."""
    vx = np.empty(samples)
    vy = np.empty(samples)
    for k in range(samples):
        th = -math.pi + 2.0 * math.pi * (k + 1) / samples  # (-π, π], θ = 0 included when even
        r = max_tracking_speed(th, T, E, v_max, w_max)
        vx[k] = r * math.cos(heading + th)
        vy[k] = r * math.sin(heading + th)
    for k in range(samples):
        a = (k - 1) % samples
        dx, dy = vx[k] - vx[a], vy[k] - vy[a]
        nrm = math.hypot(dx, dy)
        out[k, 0], out[k, 1], out[k, 2], out[k, 3] = vx[a], vy[a], dx / nrm, dy / nrm
    return samples


@njit(cache=True)
def track(vh: np.ndarray, heading: float, T: float, v_max: float, w_max: float) -> tuple[float, float]:
    """The tracking controller's (v, w) for a holonomic velocity vh (orca_ppo.md §1.5)."""
    speed = math.hypot(vh[0], vh[1])
    if speed < 1e-6:
        return 0.0, 0.0
    th = math.atan2(vh[1], vh[0]) - heading
    th = math.atan2(math.sin(th), math.cos(th))
    t_theta = max(T, abs(th) / w_max)
    w = min(max(th / t_theta, -w_max), w_max)
    v = speed if abs(th) < 1e-9 else speed * (th / 2.0) / math.tan(th / 2.0)
    return min(max(v, 0.0), v_max), w


@njit(cache=True)
def nh_orca_tracking(pos: np.ndarray, heading: np.ndarray, vel: np.ndarray, goals: np.ndarray,
                     active: np.ndarray, circ: np.ndarray, point: np.ndarray, nxt: np.ndarray,
                     prv: np.ndarray, direc: np.ndarray, convex: np.ndarray, dyn: np.ndarray,
                     params: np.ndarray, max_neighbors: int, samples: int, symmetry_breaking: bool,
                     out: np.ndarray, stats: np.ndarray) -> None:
    """[v, w] for every active UAV; arguments as nh_orca_effective's; params: neighbor_dist, tau,
    tau_obst, radius, v_max, w_max, T, E, dt, bias_distance, bias_angle. stats[0] += LP3 fallbacks."""
    nd, tau, tau_o, radius, v_max, w_max, T, E, dt, bias_d, bias_a = (
        params[0], params[1], params[2], params[3], params[4], params[5], params[6], params[7],
        params[8], params[9], params[10])
    n = pos.shape[0]
    r_eff = radius + E
    lines = np.empty((samples + point.shape[0] + circ.shape[0] + max_neighbors + dyn.shape[0] + 1, 4))
    res = np.empty(2)
    pref = np.empty(2)
    for i in range(n):
        if not active[i]:
            out[i, 0], out[i, 1] = 0.0, 0.0
            continue
        m = ahv_lines(heading[i], T, E, v_max, w_max, samples, lines)
        m = obstacle_lines(pos[i], vel[i], r_eff, tau_o, v_max, point, nxt, prv, direc, convex, lines, m)
        m = _circle_lines(pos[i], vel[i], r_eff, circ, tau_o, v_max, dt, lines, m)
        n_obst = m
        nb = neighbors_of(pos, i, nd, max_neighbors)
        for k in range(nb.shape[0]):
            orca_line(pos[i], vel[i], r_eff, pos[nb[k]], vel[nb[k]], r_eff, tau, dt, 0.5, lines[m])
            m += 1
        m = _mover_lines(pos[i], vel[i], r_eff, dyn, nd, tau, dt, lines, m)
        gx, gy = goals[i, 0] - pos[i, 0], goals[i, 1] - pos[i, 1]
        g = math.hypot(gx, gy)
        if g > v_max:
            gx, gy = gx / g * v_max, gy / g * v_max
        if symmetry_breaking and nb.shape[0] > 0:
            j = nb[0]
            if math.hypot(pos[j, 0] - pos[i, 0], pos[j, 1] - pos[i, 1]) < bias_d:
                c, s = math.cos(bias_a), math.sin(bias_a)
                gx, gy = c * gx - s * gy, s * gx + c * gy
        pref[0], pref[1] = gx, gy
        stats[0] += solve(lines, m, n_obst, v_max, pref, res)
        v, w = track(res, heading[i], T, v_max, w_max)
        out[i, 0], out[i, 1] = v, w


# --------------------------------------------------------------------------------- the policies
def _scene_obstacles(scene: SceneSpec) -> tuple[np.ndarray, list[np.ndarray], np.ndarray]:
    """(static circles (k, 3), static polygons counter-clockwise, moving obstacles' radii (q,)):
    a moving polygon enters as the circle about its centre that holds it."""
    from cacda_bench.model.geometry import Circle

    circles, polys = [], []
    for o in scene.obstacles:
        if isinstance(o.shape, Circle):
            circles.append((*o.shape.center, o.shape.radius))
        else:
            v = np.asarray(o.shape.vertices, dtype=float)
            x, y = v[:, 0], v[:, 1]
            area2 = float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
            polys.append(v if area2 > 0 else v[::-1].copy())
    dyn_r = np.array([d.shape.radius if isinstance(d.shape, Circle) else
                      float(np.max(np.hypot(*np.asarray(d.shape.vertices).T)))
                      for d in scene.dynamic_obstacles], dtype=float)
    return np.array(circles, dtype=float).reshape(-1, 3), polys, dyn_r


class NhOrcaPolicy:
    """NH-ORCA over the bench's ground truth: UAVs' and obstacles' radius, position, velocity.

    `stats`: LP3 fallbacks (decisions where LP2 was infeasible) and clipped commands, summed over
    the UAV decisions since construction."""

    name = "nh-orca"

    def __init__(self, scene: SceneSpec, config: NhOrcaConfig | None = None, dt: float = 0.1):
        self.config = c = config or NhOrcaConfig()
        if not (math.isfinite(dt) and dt > 0):
            raise UserInputError(f"NhOrcaPolicy: dt must be a finite number > 0, got {dt!r}")
        self.circ, polys, self.dyn_r = _scene_obstacles(scene)
        self.poly = polygons(polys)
        self.params = np.array([c.neighbor_dist, c.time_horizon, c.time_horizon_obst, c.radius,
                                c.effective_distance, c.margin, c.v_max, c.w_max, dt, c.slow_distance,
                                c.bias_distance, c.bias_angle])
        self.goals = np.array([u.goal for u in scene.uavs], dtype=float)
        self._stats = np.zeros(2, dtype=np.int64)

    @property
    def stats(self) -> dict[str, int]:
        return {"lp3_fallbacks": int(self._stats[0]), "clipped_commands": int(self._stats[1])}

    def describe(self) -> dict:
        return {"method": self.name, **asdict(self.config)}

    def _dyn(self, dyn_pos: np.ndarray, dyn_vel: np.ndarray) -> np.ndarray:
        if not len(self.dyn_r):
            return np.zeros((0, 5))
        return np.concatenate([dyn_pos, dyn_vel, self.dyn_r[:, None]], axis=1)

    def act(self, pos: np.ndarray, heading: np.ndarray, vel: np.ndarray, yaw_rate: np.ndarray,
            active: np.ndarray, dyn_pos: np.ndarray, dyn_vel: np.ndarray) -> np.ndarray:
        out = np.zeros((pos.shape[0], 2))
        p = self.poly
        nh_orca_effective(np.ascontiguousarray(pos, dtype=float), np.ascontiguousarray(heading, dtype=float),
                          np.ascontiguousarray(vel, dtype=float), np.ascontiguousarray(yaw_rate, dtype=float),
                          self.goals, active, self.circ, p.point, p.next, p.previous, p.direction, p.convex,
                          self._dyn(dyn_pos, dyn_vel), self.params, int(self.config.max_neighbors),
                          BIAS_RULES.index(self.config.bias), out, self._stats)
        return out


class TrackingOrcaPolicy(NhOrcaPolicy):
    """The tracking-polygon NH-ORCA (`nh-orca-tracking`); `stats` as NhOrcaPolicy's (no clipping:
    its controller's commands lie in the box by construction)."""

    name = "nh-orca-tracking"

    def __init__(self, scene: SceneSpec, config: TrackingConfig | None = None, dt: float = 0.1):
        self.config = c = config or TrackingConfig()  # type: ignore[assignment]
        if not (math.isfinite(dt) and dt > 0):
            raise UserInputError(f"TrackingOrcaPolicy: dt must be a finite number > 0, got {dt!r}")
        self.circ, polys, self.dyn_r = _scene_obstacles(scene)
        self.poly = polygons(polys)
        self.params = np.array([c.neighbor_dist, c.time_horizon, c.time_horizon_obst, c.radius,
                                c.v_max, c.w_max, c.time_to_holo, c.tracking_error, dt,
                                c.bias_distance, c.bias_angle])
        self.goals = np.array([u.goal for u in scene.uavs], dtype=float)
        self._stats = np.zeros(2, dtype=np.int64)

    def act(self, pos: np.ndarray, heading: np.ndarray, vel: np.ndarray, yaw_rate: np.ndarray,
            active: np.ndarray, dyn_pos: np.ndarray, dyn_vel: np.ndarray) -> np.ndarray:
        c = self.config
        assert isinstance(c, TrackingConfig)
        out = np.zeros((pos.shape[0], 2))
        p = self.poly
        nh_orca_tracking(np.ascontiguousarray(pos, dtype=float), np.ascontiguousarray(heading, dtype=float),
                         np.ascontiguousarray(vel, dtype=float), self.goals, active, self.circ, p.point,
                         p.next, p.previous, p.direction, p.convex, self._dyn(dyn_pos, dyn_vel), self.params,
                         int(c.max_neighbors), int(c.polygon_samples), c.symmetry_breaking, out, self._stats)
        return out


def orca_policy(method: str, scene: SceneSpec, dt: float = 0.1) -> NhOrcaPolicy:
    """The ORCA method `method` (one of ORCA_METHODS) with its default settings."""
    if method == "nh-orca":
        return NhOrcaPolicy(scene, dt=dt)
    if method == "nh-orca-tracking":
        return TrackingOrcaPolicy(scene, dt=dt)
    raise UserInputError(f"unknown ORCA method {method!r}; choose from {', '.join(ORCA_METHODS)}")
