"""The 2-D LiDAR: rays against circles and segments, the other UAVs as squares, compiled."""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cacda_bench.train.sim2d.config import UAV_HALF_SIZE


@njit(cache=True)
def _ray_circle(ox: float, oy: float, dx: float, dy: float, cx: float, cy: float, r: float) -> float:
    fx, fy = ox - cx, oy - cy
    b = fx * dx + fy * dy
    c = fx * fx + fy * fy - r * r
    disc = b * b - c
    if disc < 0.0:
        return math.inf
    s = math.sqrt(disc)
    t = -b - s
    if t >= 0.0:
        return t
    t = -b + s  # origin inside: the exit point, as MuJoCo's rays do
    return t if t >= 0.0 else math.inf


@njit(cache=True)
def _ray_segment(ox: float, oy: float, dx: float, dy: float, ax: float, ay: float, bx: float,
                 by: float) -> float:
    ex, ey = bx - ax, by - ay
    den = dx * ey - dy * ex
    if abs(den) < 1e-15:
        return math.inf
    wx, wy = ax - ox, ay - oy
    t = (wx * ey - wy * ex) / den
    u = (wx * dy - wy * dx) / den
    if t >= 0.0 and 0.0 <= u <= 1.0:
        return t
    return math.inf


@njit(cache=True)
def cast(ox: float, oy: float, yaw: float, angles: np.ndarray, max_range: float,
         kind: np.ndarray, circ: np.ndarray, verts: np.ndarray, start: np.ndarray,
         bound: np.ndarray, squares: np.ndarray, skip: int, out: np.ndarray,
         zs: np.ndarray | None = None, z0: float = 0.0, sx: float = 0.0, sy: float = 0.0,
         half_h: float = math.inf) -> None:
    """Distances along `angles` (rad, body frame) from (ox, oy) with heading yaw; max_range on a
    miss. Static footprints (FootprintSet arrays, bounding circles `bound` (F, 3)) and squares
    (K, 4, 2) of the other UAVs (index `skip` is the caster itself). Range culling first.
    With `zs` (K,) the other UAVs' altitudes, a square's hit at range t counts only where the ring's
    height, z0 - t (sx, sy)·u, is within half_h of its UAV's altitude (u the beam's direction)."""
    nf = kind.shape[0]
    cand = np.empty(nf, dtype=np.int64)
    nc = 0
    for k in range(nf):
        if math.hypot(bound[k, 0] - ox, bound[k, 1] - oy) - bound[k, 2] < max_range:
            cand[nc] = k
            nc += 1
    sq = np.empty(squares.shape[0], dtype=np.int64)
    ns = 0
    reach = max_range + UAV_HALF_SIZE * math.sqrt(2.0)
    for j in range(squares.shape[0]):
        if j != skip:
            cx = 0.25 * (squares[j, 0, 0] + squares[j, 1, 0] + squares[j, 2, 0] + squares[j, 3, 0])
            cy = 0.25 * (squares[j, 0, 1] + squares[j, 1, 1] + squares[j, 2, 1] + squares[j, 3, 1])
            if math.hypot(cx - ox, cy - oy) < reach:
                sq[ns] = j
                ns += 1
    for b in range(angles.shape[0]):
        a = yaw + angles[b]
        dx, dy = math.cos(a), math.sin(a)
        best = max_range
        for q in range(nc):
            k = cand[q]
            if kind[k] == 0:
                t = _ray_circle(ox, oy, dx, dy, circ[k, 0], circ[k, 1], circ[k, 2])
            else:
                t = math.inf
                n = start[k + 1] - start[k]
                for e in range(n):
                    i0 = start[k] + e
                    i1 = start[k] + (e + 1) % n
                    t = min(t, _ray_segment(ox, oy, dx, dy, verts[i0, 0], verts[i0, 1],
                                            verts[i1, 0], verts[i1, 1]))
            best = min(best, t)
        slope = sx * dx + sy * dy
        for q in range(ns):
            j = sq[q]
            t = math.inf
            for e in range(4):
                e1 = (e + 1) % 4
                t = min(t, _ray_segment(ox, oy, dx, dy, squares[j, e, 0], squares[j, e, 1],
                                        squares[j, e1, 0], squares[j, e1, 1]))
            if t < best and (zs is None or abs(z0 - t * slope - zs[j]) <= half_h):
                best = t
        out[b] = best


@njit(cache=True)
def _squares(pos: np.ndarray, yaw: np.ndarray, out: np.ndarray) -> None:
    h = UAV_HALF_SIZE
    for j in range(pos.shape[0]):
        c, s = math.cos(yaw[j]), math.sin(yaw[j])
        for e, (lx, ly) in enumerate(((-h, -h), (h, -h), (h, h), (-h, h))):
            out[j, e, 0] = pos[j, 0] + c * lx - s * ly
            out[j, e, 1] = pos[j, 1] + s * lx + c * ly
