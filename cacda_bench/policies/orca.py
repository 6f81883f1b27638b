"""ORCA (RVO2's half-planes and linear programs) and NH-ORCA for the unicycle, compiled.

Holonomic core (van den Berg et al.; RVO2 `Agent.cc`): one ORCA half-plane per neighbour (the
nearest `max_neighbors` within `neighbor_dist`, reciprocal: responsibility 0.5), LP2 over the
speed disc, LP3 (minimum maximum violation) when LP2 is infeasible. A line (point P, direction d)
permits the velocities on its left: det(d, P − v) <= 0. Tested against pyrvo (RVO2's bindings).

NH-ORCA (Alonso-Mora et al. 2010, ../shared/reference/orca_ppo.md §1): each UAV chooses a
holonomic velocity inside P_AHV, the polygon of velocities a tracking controller can follow with
error <= E (hard lines, first), with radii enlarged by E; obstacles and the dynamic obstacle are
non-reciprocating agents (responsibility 1; static ones hard, moving ones soft); the result maps
to (v, w) with the same controller. Obstacles enter as circles (centre, radius), as the paper
gives them to ORCA ("the radius and position of obstacles", §4.1): a polygon by its enclosing
circle. Symmetry breaking (ours, not the paper's; documented in orca_ppo.md §1.6): with a
neighbour nearer than 3 m the preferred velocity turns 30° to the right, since exactly symmetric
swaps otherwise deadlock at the combined radius.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from cacda_bench.model.scene import SceneSpec

RVO_EPSILON = 1e-5


@dataclass(frozen=True)
class OrcaConfig:
    """The paper's settings (§4.1) and ours where it is silent."""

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


@njit(cache=True)
def _det(ax: float, ay: float, bx: float, by: float) -> float:
    return ax * by - ay * bx


@njit(cache=True)
def orca_line(pa: np.ndarray, va: np.ndarray, ra: float, pb: np.ndarray, vb: np.ndarray, rb: float,
              tau: float, dt: float, alpha: float, out: np.ndarray) -> None:
    """RVO2's half-plane for A against B (Agent.cc 542-609); out = (Px, Py, dx, dy)."""
    px, py = pb[0] - pa[0], pb[1] - pa[1]
    vx, vy = va[0] - vb[0], va[1] - vb[1]
    dist2 = px * px + py * py
    R = ra + rb
    R2 = R * R
    if dist2 > R2:
        inv = 1.0 / tau
        wx, wy = vx - inv * px, vy - inv * py
        w2 = wx * wx + wy * wy
        dot1 = wx * px + wy * py
        if dot1 < 0.0 and dot1 * dot1 > R2 * w2:
            wl = math.sqrt(w2)
            nx, ny = wx / wl, wy / wl
            dx, dy = ny, -nx
            ux, uy = (R * inv - wl) * nx, (R * inv - wl) * ny
        else:
            leg = math.sqrt(dist2 - R2)
            if _det(px, py, wx, wy) > 0.0:
                dx = (px * leg - py * R) / dist2
                dy = (px * R + py * leg) / dist2
            else:
                dx = -(px * leg + py * R) / dist2
                dy = -(-px * R + py * leg) / dist2
            dv = vx * dx + vy * dy
            ux, uy = dv * dx - vx, dv * dy - vy
    else:
        inv = 1.0 / dt
        wx, wy = vx - inv * px, vy - inv * py
        wl = math.sqrt(wx * wx + wy * wy)
        nx, ny = wx / wl, wy / wl
        dx, dy = ny, -nx
        ux, uy = (R * inv - wl) * nx, (R * inv - wl) * ny
    out[0] = va[0] + alpha * ux
    out[1] = va[1] + alpha * uy
    out[2] = dx
    out[3] = dy


@njit(cache=True)
def _lp1(lines: np.ndarray, i: int, radius: float, ox: float, oy: float, dir_opt: bool,
         res: np.ndarray) -> bool:
    px, py, dx, dy = lines[i, 0], lines[i, 1], lines[i, 2], lines[i, 3]
    dot = px * dx + py * dy
    disc = dot * dot + radius * radius - (px * px + py * py)
    if disc < 0.0:
        return False
    sq = math.sqrt(disc)
    t_left, t_right = -dot - sq, -dot + sq
    for j in range(i):
        den = _det(dx, dy, lines[j, 2], lines[j, 3])
        num = _det(lines[j, 2], lines[j, 3], px - lines[j, 0], py - lines[j, 1])
        if abs(den) <= RVO_EPSILON:
            if num < 0.0:
                return False
            continue
        t = num / den
        if den >= 0.0:
            t_right = min(t_right, t)
        else:
            t_left = max(t_left, t)
        if t_left > t_right:
            return False
    if dir_opt:
        t = t_right if ox * dx + oy * dy > 0.0 else t_left
    else:
        t = dx * (ox - px) + dy * (oy - py)
        t = min(max(t, t_left), t_right)
    res[0] = px + t * dx
    res[1] = py + t * dy
    return True


@njit(cache=True)
def lp2(lines: np.ndarray, n: int, radius: float, ox: float, oy: float, dir_opt: bool,
        res: np.ndarray) -> int:
    """RVO2 linearProgram2 over lines[:n]; returns n on success or the failing line index."""
    if dir_opt:
        res[0], res[1] = ox * radius, oy * radius
    elif ox * ox + oy * oy > radius * radius:
        norm = math.hypot(ox, oy)
        res[0], res[1] = ox / norm * radius, oy / norm * radius
    else:
        res[0], res[1] = ox, oy
    tmp = np.empty(2)
    for i in range(n):
        if _det(lines[i, 2], lines[i, 3], lines[i, 0] - res[0], lines[i, 1] - res[1]) > 0.0:
            tmp[0], tmp[1] = res[0], res[1]
            if not _lp1(lines, i, radius, ox, oy, dir_opt, res):
                res[0], res[1] = tmp[0], tmp[1]
                return i
    return n


@njit(cache=True)
def lp3(lines: np.ndarray, n: int, n_obst: int, begin: int, radius: float, res: np.ndarray) -> None:
    """RVO2 linearProgram3: keep lines[:n_obst] hard, minimize the worst soft violation."""
    distance = 0.0
    proj = np.empty((n, 4))
    tmp = np.empty(2)
    for i in range(begin, n):
        if _det(lines[i, 2], lines[i, 3], lines[i, 0] - res[0], lines[i, 1] - res[1]) > distance:
            m = 0
            for k in range(n_obst):
                proj[m] = lines[k]
                m += 1
            for j in range(n_obst, i):
                D = _det(lines[i, 2], lines[i, 3], lines[j, 2], lines[j, 3])
                if abs(D) <= RVO_EPSILON:
                    if lines[i, 2] * lines[j, 2] + lines[i, 3] * lines[j, 3] > 0.0:
                        continue
                    ptx = 0.5 * (lines[i, 0] + lines[j, 0])
                    pty = 0.5 * (lines[i, 1] + lines[j, 1])
                else:
                    s = _det(lines[j, 2], lines[j, 3], lines[i, 0] - lines[j, 0],
                             lines[i, 1] - lines[j, 1]) / D
                    ptx = lines[i, 0] + s * lines[i, 2]
                    pty = lines[i, 1] + s * lines[i, 3]
                ddx, ddy = lines[j, 2] - lines[i, 2], lines[j, 3] - lines[i, 3]
                nrm = math.hypot(ddx, ddy)
                proj[m, 0], proj[m, 1], proj[m, 2], proj[m, 3] = ptx, pty, ddx / nrm, ddy / nrm
                m += 1
            tmp[0], tmp[1] = res[0], res[1]
            if lp2(proj, m, radius, -lines[i, 3], lines[i, 2], True, res) < m:
                res[0], res[1] = tmp[0], tmp[1]
            distance = _det(lines[i, 2], lines[i, 3], lines[i, 0] - res[0], lines[i, 1] - res[1])


@njit(cache=True)
def solve(lines: np.ndarray, n: int, n_obst: int, radius: float, pref: np.ndarray,
          res: np.ndarray) -> None:
    """RVO2's driver: LP2, then LP3 from the failing line."""
    f = lp2(lines, n, radius, pref[0], pref[1], False, res)
    if f < n:
        lp3(lines, n, n_obst, f, radius, res)


@njit(cache=True)
def holonomic_step(pos: np.ndarray, vel: np.ndarray, pref: np.ndarray, radius: float,
                   v_max: float, neighbor_dist: float, max_neighbors: int, tau: float,
                   dt: float, out: np.ndarray) -> None:
    """New velocities of every agent (RVO2 doStep without the integration), agents only."""
    n = pos.shape[0]
    lines = np.empty((max_neighbors, 4))
    res = np.empty(2)
    for i in range(n):
        m = _neighbors(pos, i, neighbor_dist, max_neighbors)
        for k in range(m.shape[0]):
            orca_line(pos[i], vel[i], radius, pos[m[k]], vel[m[k]], radius, tau, dt, 0.5, lines[k])
        solve(lines, m.shape[0], 0, v_max, pref[i], res)
        out[i, 0], out[i, 1] = res[0], res[1]


@njit(cache=True)
def _neighbors(pos: np.ndarray, i: int, neighbor_dist: float, max_neighbors: int) -> np.ndarray:
    """Indices of the nearest `max_neighbors` agents with distance² < neighbor_dist², ascending."""
    n = pos.shape[0]
    d = np.empty(n)
    for j in range(n):
        d[j] = (pos[j, 0] - pos[i, 0]) ** 2 + (pos[j, 1] - pos[i, 1]) ** 2 if j != i else np.inf
    order = np.argsort(d, kind="mergesort")
    k = 0
    while k < min(max_neighbors, n) and d[order[k]] < neighbor_dist * neighbor_dist:
        k += 1
    return order[:k]


# ------------------------------------------------------------------------------ NH-ORCA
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
    """The tracking controller's (v, w) for a holonomic velocity vh (§1.5)."""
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
def nh_orca(pos: np.ndarray, heading: np.ndarray, vel: np.ndarray, goals: np.ndarray,
            active: np.ndarray, obst: np.ndarray, dyn: np.ndarray, params: np.ndarray,
            max_neighbors: int, samples: int, symmetry_breaking: bool, out: np.ndarray) -> None:
    """[v, w] for every active UAV.

    pos, vel (n, 2) world m, m/s; heading (n,) rad; goals (n, 2); obst (k, 3) static circles
    (x, y, r); dyn (q, 5) moving circles (x, y, vx, vy, r); params: neighbor_dist, tau,
    tau_obst, radius, v_max, w_max, T, E, dt, bias_distance, bias_angle."""
    nd, tau, tau_o, radius, v_max, w_max, T, E, dt, bias_d, bias_a = (
        params[0], params[1], params[2], params[3], params[4], params[5], params[6], params[7],
        params[8], params[9], params[10])
    n = pos.shape[0]
    r_eff = radius + E
    cap = samples + obst.shape[0] + max_neighbors + dyn.shape[0]
    lines = np.empty((cap, 4))
    res = np.empty(2)
    pref = np.empty(2)
    zero = np.zeros(2)
    for i in range(n):
        if not active[i]:
            out[i, 0], out[i, 1] = 0.0, 0.0
            continue
        m = ahv_lines(heading[i], T, E, v_max, w_max, samples, lines)
        for k in range(obst.shape[0]):
            c = obst[k]
            if math.hypot(c[0] - pos[i, 0], c[1] - pos[i, 1]) - c[2] < tau_o * v_max + r_eff:
                orca_line(pos[i], vel[i], r_eff, c[0:2], zero, c[2], tau_o, dt, 1.0, lines[m])
                m += 1
        n_obst = m
        nb = _neighbors(pos, i, nd, max_neighbors)
        for k in range(nb.shape[0]):
            orca_line(pos[i], vel[i], r_eff, pos[nb[k]], vel[nb[k]], r_eff, tau, dt, 0.5, lines[m])
            m += 1
        for k in range(dyn.shape[0]):
            c = dyn[k]
            if math.hypot(c[0] - pos[i, 0], c[1] - pos[i, 1]) < nd + c[4]:
                orca_line(pos[i], vel[i], r_eff, c[0:2], c[2:4], c[4], tau, dt, 1.0, lines[m])
                m += 1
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
        solve(lines, m, n_obst, v_max, pref, res)
        v, w = track(res, heading[i], T, v_max, w_max)
        out[i, 0], out[i, 1] = v, w


class NhOrcaPolicy:
    """NH-ORCA over the bench's ground truth: UAVs' and obstacles' radius, position, velocity."""

    name = "nh-orca"

    def __init__(self, scene: SceneSpec, config: OrcaConfig | None = None, dt: float = 0.1):
        from cacda_bench.model.geometry import Circle

        self.config = c = config or OrcaConfig()
        circles = []
        for o in scene.obstacles:
            if isinstance(o.shape, Circle):
                circles.append((*o.shape.center, o.shape.radius))
            else:
                v = np.asarray(o.shape.vertices)
                ctr = v.mean(axis=0)
                circles.append((ctr[0], ctr[1], float(np.max(np.hypot(*(v - ctr).T)))))
        self.obst = np.array(circles, dtype=float).reshape(-1, 3)
        self.dyn_r = np.array([d.shape.radius if isinstance(d.shape, Circle) else
                               float(np.max(np.hypot(*np.asarray(d.shape.vertices).T)))
                               for d in scene.dynamic_obstacles], dtype=float)
        self.params = np.array([c.neighbor_dist, c.time_horizon, c.time_horizon_obst, c.radius,
                                c.v_max, c.w_max, c.time_to_holo, c.tracking_error, dt,
                                c.bias_distance, c.bias_angle])
        self.goals = np.array([u.goal for u in scene.uavs])

    def act(self, pos: np.ndarray, heading: np.ndarray, vel: np.ndarray, active: np.ndarray,
            dyn_pos: np.ndarray, dyn_vel: np.ndarray) -> np.ndarray:
        dyn = np.concatenate([dyn_pos, dyn_vel, self.dyn_r[:, None]], axis=1) if len(self.dyn_r) \
            else np.zeros((0, 5))
        out = np.zeros((pos.shape[0], 2))
        nh_orca(np.ascontiguousarray(pos, dtype=float), np.ascontiguousarray(heading, dtype=float),
                np.ascontiguousarray(vel, dtype=float), self.goals, active, self.obst, dyn,
                self.params, self.config.max_neighbors, self.config.polygon_samples,
                self.config.symmetry_breaking, out)
        return out
