"""RVO2's ORCA in numba: agent half-planes, polygon obstacles, and the linear programs.

A from-scratch port of the equations of RVO2 (van den Berg et al.; `Agent.cc`, `RVOSimulator.cc`,
`KdTree.cc` of snape/RVO2, which pyrvo vendors), float64 throughout:

- one ORCA half-plane per agent neighbour (the nearest `max_neighbors` strictly within
  `neighbor_dist`, ascending distance), with a responsibility `alpha` (RVO2: 0.5; 1 for an agent
  that does not respond, e.g. a moving obstacle);
- polygon obstacles as RVO2 builds them (`polygons`: vertices counter-clockwise, a 2-vertex
  obstacle a segment; each edge's next/previous vertex, unit direction and convexity), their
  half-planes from the edges within (tau_obst * v_max + radius) that the agent sees from outside,
  nearest first, skipping an edge an earlier line already covers, all of responsibility 1;
- LP2 over the speed disc, LP3 (minimum maximum violation of the soft lines, the first
  `n_obst` kept hard) when LP2 is infeasible: the result is always finite.

A line (point P, direction d) permits the velocities on its left: det(d, P - v) <= 0. RVO2's
obstacle kd-tree is replaced by a linear scan that finds the same edges (the tree only prunes
edges farther than the range); RVO2's tree may split an edge that straddles a splitting line,
which this port never does. Tested step by step against pyrvo, agents only and with RVO2's Blocks
obstacles (tests/test_rvo.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

RVO_EPSILON = 1e-5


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
          res: np.ndarray) -> int:
    """RVO2's driver: LP2, then LP3 from the failing line; returns 1 if LP3 ran, else 0."""
    f = lp2(lines, n, radius, pref[0], pref[1], False, res)
    if f < n:
        lp3(lines, n, n_obst, f, radius, res)
        return 1
    return 0


@njit(cache=True)
def neighbors_of(pos: np.ndarray, i: int, neighbor_dist: float, max_neighbors: int) -> np.ndarray:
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


@dataclass(frozen=True)
class Polygons:
    """Obstacle vertices as RVO2 stores them (`RVOSimulator::addObstacle`)."""

    point: np.ndarray  # (m, 2) m
    next: np.ndarray  # (m,) int64: the next vertex of the same obstacle
    previous: np.ndarray  # (m,) int64
    direction: np.ndarray  # (m, 2) unit vector to the next vertex
    convex: np.ndarray  # (m,) bool

    @property
    def size(self) -> int:
        return int(self.point.shape[0])


def polygons(obstacles: list[np.ndarray] | list[list[tuple[float, float]]]) -> Polygons:
    """RVO2's obstacle vertices for a list of obstacles, each (k, 2) with k >= 2, counter-clockwise
    (clockwise: an obstacle whose outside is the inside, RVO2's bounding walls)."""
    pts: list[np.ndarray] = []
    nxt: list[int] = []
    prv: list[int] = []
    dirs: list[np.ndarray] = []
    convex: list[bool] = []
    for verts in obstacles:
        v = np.asarray(verts, dtype=float).reshape(-1, 2)
        k = len(v)
        if k < 2:
            raise ValueError(f"an obstacle needs at least 2 vertices, got {k}")
        base = len(pts)
        for i in range(k):
            a, b, c = v[i - 1], v[i], v[(i + 1) % k]
            d = c - b
            nd = math.hypot(d[0], d[1])
            if nd == 0.0:
                raise ValueError(f"obstacle vertices {i} and {(i + 1) % k} coincide at {tuple(b)}")
            pts.append(b)
            nxt.append(base + (i + 1) % k)
            prv.append(base + (i - 1) % k)
            dirs.append(d / nd)
            # leftOf(previous, this, next) >= 0: det(a - c, b - a)
            convex.append(k == 2 or (a[0] - c[0]) * (b[1] - a[1]) - (a[1] - c[1]) * (b[0] - a[0]) >= 0.0)
    return Polygons(np.array(pts, dtype=float).reshape(-1, 2), np.array(nxt, dtype=np.int64),
                    np.array(prv, dtype=np.int64), np.array(dirs, dtype=float).reshape(-1, 2),
                    np.array(convex, dtype=np.bool_))


NO_POLYGONS = polygons([])


@njit(cache=True)
def _left_of(ax: float, ay: float, bx: float, by: float, cx: float, cy: float) -> float:
    return _det(ax - cx, ay - cy, bx - ax, by - ay)


@njit(cache=True)
def _cutoff_circle_line(vx: float, vy: float, cx: float, cy: float, r: float, line: np.ndarray) -> None:
    """The ORCA line of velocity (vx, vy) projected on the cut-off circle at (cx, cy) of radius r (RVO2's
    velocity-obstacle cut-off at a vertex): the tangent at the projection, pointing clockwise."""
    wx, wy = vx - cx, vy - cy
    wl = math.hypot(wx, wy)
    ux, uy = wx / wl, wy / wl
    line[0], line[1] = cx + r * ux, cy + r * uy
    line[2], line[3] = uy, -ux


@njit(cache=True)
def _edge_line(cx: float, cy: float, dx: float, dy: float, r: float, line: np.ndarray) -> None:
    """The ORCA line along direction (dx, dy) through the point r to its left of (cx, cy): a cut-off edge
    or a leg of the velocity obstacle."""
    line[0], line[1] = cx - r * dy, cy + r * dx
    line[2], line[3] = dx, dy


@njit(cache=True)
def obstacle_lines(pos: np.ndarray, vel: np.ndarray, radius: float, tau_obst: float, v_max: float,
                   point: np.ndarray, nxt: np.ndarray, prv: np.ndarray, direc: np.ndarray,
                   convex: np.ndarray, lines: np.ndarray, m: int) -> int:
    """RVO2's obstacle half-planes (`Agent::computeNewVelocity`, the obstacle part) appended to
    lines[m:]; returns the new count. `pos`, `vel`: the agent's position and current velocity."""
    ne = point.shape[0]
    if ne == 0:
        return m
    m0 = m
    cx, cy = pos[0], pos[1]
    rng = tau_obst * v_max + radius
    range_sq = rng * rng
    # the obstacle neighbours: edges seen from their right (outside), segment distance < range
    dist = np.empty(ne)
    order = np.empty(ne, dtype=np.int64)
    k = 0
    for e in range(ne):
        ax, ay = point[e, 0], point[e, 1]
        bx, by = point[nxt[e], 0], point[nxt[e], 1]
        if _left_of(ax, ay, bx, by, cx, cy) >= 0.0:
            continue
        ex, ey = bx - ax, by - ay
        r = ((cx - ax) * ex + (cy - ay) * ey) / (ex * ex + ey * ey)
        if r < 0.0:
            d2 = (cx - ax) ** 2 + (cy - ay) ** 2
        elif r > 1.0:
            d2 = (cx - bx) ** 2 + (cy - by) ** 2
        else:
            d2 = (cx - ax - r * ex) ** 2 + (cy - ay - r * ey) ** 2
        if d2 < range_sq:  # insertion sort, ascending, ties in scan order
            j = k
            while j > 0 and d2 < dist[j - 1]:
                dist[j] = dist[j - 1]
                order[j] = order[j - 1]
                j -= 1
            dist[j] = d2
            order[j] = e
            k += 1
    inv = 1.0 / tau_obst
    r2 = radius * radius
    vx, vy = vel[0], vel[1]
    for q in range(k):
        o1 = order[q]
        o2 = nxt[o1]
        r1x, r1y = point[o1, 0] - cx, point[o1, 1] - cy
        r2x, r2y = point[o2, 0] - cx, point[o2, 1] - cy
        covered = False
        for j in range(m0, m):
            if (_det(inv * r1x - lines[j, 0], inv * r1y - lines[j, 1], lines[j, 2], lines[j, 3])
                    - inv * radius >= -RVO_EPSILON
                    and _det(inv * r2x - lines[j, 0], inv * r2y - lines[j, 1], lines[j, 2], lines[j, 3])
                    - inv * radius >= -RVO_EPSILON):
                covered = True
                break
        if covered:
            continue
        d1 = r1x * r1x + r1y * r1y
        d2 = r2x * r2x + r2y * r2y
        ox, oy = point[o2, 0] - point[o1, 0], point[o2, 1] - point[o1, 1]
        s = (-r1x * ox - r1y * oy) / (ox * ox + oy * oy)
        dlx, dly = -r1x - s * ox, -r1y - s * oy
        dist_line = dlx * dlx + dly * dly
        if s < 0.0 and d1 <= r2:  # collision with the left vertex; ignored if non-convex
            if convex[o1]:
                nn = math.sqrt(d1)
                lines[m, 0], lines[m, 1], lines[m, 2], lines[m, 3] = 0.0, 0.0, -r1y / nn, r1x / nn
                m += 1
            continue
        if s > 1.0 and d2 <= r2:  # collision with the right vertex
            if convex[o2] and _det(r2x, r2y, direc[o2, 0], direc[o2, 1]) >= 0.0:
                nn = math.sqrt(d2)
                lines[m, 0], lines[m, 1], lines[m, 2], lines[m, 3] = 0.0, 0.0, -r2y / nn, r2x / nn
                m += 1
            continue
        if 0.0 <= s <= 1.0 and dist_line <= r2:  # collision with the segment
            lines[m, 0], lines[m, 1], lines[m, 2], lines[m, 3] = 0.0, 0.0, -direc[o1, 0], -direc[o1, 1]
            m += 1
            continue
        # no collision: the legs (oblique view: both from one vertex; non-convex: the cut-off line)
        if s < 0.0 and dist_line <= r2:
            if not convex[o1]:
                continue
            o2 = o1
            leg = math.sqrt(d1 - r2)
            llx, lly = (r1x * leg - r1y * radius) / d1, (r1x * radius + r1y * leg) / d1
            rlx, rly = (r1x * leg + r1y * radius) / d1, (-r1x * radius + r1y * leg) / d1
        elif s > 1.0 and dist_line <= r2:
            if not convex[o2]:
                continue
            o1 = o2
            leg = math.sqrt(d2 - r2)
            llx, lly = (r2x * leg - r2y * radius) / d2, (r2x * radius + r2y * leg) / d2
            rlx, rly = (r2x * leg + r2y * radius) / d2, (-r2x * radius + r2y * leg) / d2
        else:
            if convex[o1]:
                leg = math.sqrt(d1 - r2)
                llx, lly = (r1x * leg - r1y * radius) / d1, (r1x * radius + r1y * leg) / d1
            else:
                llx, lly = -direc[o1, 0], -direc[o1, 1]
            if convex[o2]:
                leg = math.sqrt(d2 - r2)
                rlx, rly = (r2x * leg + r2y * radius) / d2, (-r2x * radius + r2y * leg) / d2
            else:
                rlx, rly = direc[o1, 0], direc[o1, 1]
        # a leg pointing into the neighbouring edge is replaced by that edge ("foreign": no line)
        left_nb = prv[o1]
        left_foreign = False
        right_foreign = False
        if convex[o1] and _det(llx, lly, -direc[left_nb, 0], -direc[left_nb, 1]) >= 0.0:
            llx, lly = -direc[left_nb, 0], -direc[left_nb, 1]
            left_foreign = True
        if convex[o2] and _det(rlx, rly, direc[o2, 0], direc[o2, 1]) <= 0.0:
            rlx, rly = direc[o2, 0], direc[o2, 1]
            right_foreign = True
        lcx, lcy = inv * (point[o1, 0] - cx), inv * (point[o1, 1] - cy)
        rcx, rcy = inv * (point[o2, 0] - cx), inv * (point[o2, 1] - cy)
        cvx, cvy = rcx - lcx, rcy - lcy
        same = o1 == o2
        t = 0.5 if same else ((vx - lcx) * cvx + (vy - lcy) * cvy) / (cvx * cvx + cvy * cvy)
        t_left = (vx - lcx) * llx + (vy - lcy) * lly
        t_right = (vx - rcx) * rlx + (vy - rcy) * rly
        if (t < 0.0 and t_left < 0.0) or (same and t_left < 0.0 and t_right < 0.0):
            _cutoff_circle_line(vx, vy, lcx, lcy, radius * inv, lines[m])
            m += 1
            continue
        if t > 1.0 and t_right < 0.0:
            _cutoff_circle_line(vx, vy, rcx, rcy, radius * inv, lines[m])
            m += 1
            continue
        dsc = np.inf if (t < 0.0 or t > 1.0 or same) else \
            (vx - lcx - t * cvx) ** 2 + (vy - lcy - t * cvy) ** 2
        dsl = np.inf if t_left < 0.0 else (vx - lcx - t_left * llx) ** 2 + (vy - lcy - t_left * lly) ** 2
        dsr = np.inf if t_right < 0.0 else \
            (vx - rcx - t_right * rlx) ** 2 + (vy - rcy - t_right * rly) ** 2
        if dsc <= dsl and dsc <= dsr:  # the cut-off line
            _edge_line(lcx, lcy, -direc[o1, 0], -direc[o1, 1], radius * inv, lines[m])
            m += 1
            continue
        if dsl <= dsr:  # the left leg
            if left_foreign:
                continue
            _edge_line(lcx, lcy, llx, lly, radius * inv, lines[m])
            m += 1
            continue
        if right_foreign:  # the right leg
            continue
        _edge_line(rcx, rcy, -rlx, -rly, radius * inv, lines[m])
        m += 1
    return m


@njit(cache=True)
def holonomic_step(pos: np.ndarray, vel: np.ndarray, pref: np.ndarray, radius: float,
                   v_max: float, neighbor_dist: float, max_neighbors: int, tau: float,
                   tau_obst: float, dt: float, point: np.ndarray, nxt: np.ndarray, prv: np.ndarray,
                   direc: np.ndarray, convex: np.ndarray, out: np.ndarray) -> int:
    """New velocities of every agent (RVO2 doStep without the integration): polygon obstacles (hard)
    and agents (reciprocal). Returns how many agents needed LP3."""
    n = pos.shape[0]
    lines = np.empty((max_neighbors + point.shape[0] + 1, 4))
    res = np.empty(2)
    fallbacks = 0
    for i in range(n):
        m = obstacle_lines(pos[i], vel[i], radius, tau_obst, v_max, point, nxt, prv, direc, convex,
                           lines, 0)
        n_obst = m
        nb = neighbors_of(pos, i, neighbor_dist, max_neighbors)
        for k in range(nb.shape[0]):
            orca_line(pos[i], vel[i], radius, pos[nb[k]], vel[nb[k]], radius, tau, dt, 0.5, lines[m])
            m += 1
        fallbacks += solve(lines, m, n_obst, v_max, pref[i], res)
        out[i, 0], out[i, 1] = res[0], res[1]
    return fallbacks
