"""Obstacle footprints in the plane, shared by the 3-D bench (extruded to a height) and the 2-D
trainer: circles and convex polygons, world ENU metres."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit


@dataclass(frozen=True)
class Circle:
    center: tuple[float, float]
    radius: float

    def distances(self, pts: np.ndarray) -> np.ndarray:
        """Distances (m,) of points (m, 2) to the disc (0 inside)."""
        p = np.asarray(pts, dtype=float)
        return np.maximum(0.0, np.hypot(p[:, 0] - self.center[0], p[:, 1] - self.center[1]) - self.radius)

    def distance(self, p: np.ndarray) -> float:
        """Distance from point p (2,) to the footprint (0 inside)."""
        return max(0.0, math.hypot(p[0] - self.center[0], p[1] - self.center[1]) - self.radius)

    def centered(self) -> Circle:
        return Circle((0.0, 0.0), self.radius)

    def translated(self, dx: float, dy: float) -> Circle:
        return Circle((self.center[0] + dx, self.center[1] + dy), self.radius)


@dataclass(frozen=True)
class Polygon:
    """A convex polygon, vertices counter-clockwise."""

    vertices: tuple[tuple[float, float], ...]

    def distances(self, pts: np.ndarray) -> np.ndarray:
        """Distances (m,) of points (m, 2) to the polygon (0 inside)."""
        a = np.asarray(self.vertices, dtype=float)
        e = np.roll(a, -1, axis=0) - a  # (k, 2)
        d = np.asarray(pts, dtype=float)[:, None, :2] - a[None]  # (m, k, 2)
        inside = np.all(e[None, :, 0] * d[..., 1] - e[None, :, 1] * d[..., 0] >= 0.0, axis=1)
        t = np.clip(np.einsum("mkj,kj->mk", d, e) / np.einsum("kj,kj->k", e, e), 0.0, 1.0)
        near = np.min(np.hypot(*(d - t[..., None] * e[None]).transpose(2, 0, 1)), axis=1)
        return np.where(inside, 0.0, near)

    def distance(self, p: np.ndarray) -> float:
        """Distance from point p (2,) to the polygon (0 inside): the nearest edge, all edges at once."""
        a = np.asarray(self.vertices, dtype=float)
        e = np.roll(a, -1, axis=0) - a
        d = np.asarray(p, dtype=float)[:2] - a
        if np.all(e[:, 0] * d[:, 1] - e[:, 1] * d[:, 0] >= 0.0):  # left of every edge: inside
            return 0.0
        t = np.clip(np.einsum("ij,ij->i", d, e) / np.einsum("ij,ij->i", e, e), 0.0, 1.0)
        return float(np.min(np.hypot(*(d - t[:, None] * e).T)))

    def centered(self) -> Polygon:
        c = np.mean(np.asarray(self.vertices), axis=0)
        return Polygon(tuple((x - c[0], y - c[1]) for x, y in self.vertices))

    def translated(self, dx: float, dy: float) -> Polygon:
        return Polygon(tuple((x + dx, y + dy) for x, y in self.vertices))


Footprint = Circle | Polygon


def is_convex_ccw(vertices: tuple[tuple[float, float], ...]) -> bool:
    v = np.asarray(vertices, dtype=float)
    n = len(v)
    if n < 3:
        return False
    for i in range(n):
        a, b, c = v[i], v[(i + 1) % n], v[(i + 2) % n]
        if (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]) <= 0.0:
            return False
    return True


class FootprintSet:
    """Footprints packed for compiled kernels: circles and convex polygons in one list.

    `kind` (F,) 0 = circle, 1 = polygon; `circ` (F, 3) centre and radius (circles);
    polygon k's vertices are `verts[start[k]:start[k + 1]]`, counter-clockwise. Each footprint
    can be translated at call time (dynamic obstacles) by `offsets` (F, 2).
    """

    def __init__(self, shapes: list[Footprint]):
        self.size = len(shapes)
        self.kind = np.zeros(self.size, dtype=np.int64)
        self.circ = np.zeros((self.size, 3))
        verts: list[tuple[float, float]] = []
        start = [0]
        for k, sh in enumerate(shapes):
            if isinstance(sh, Circle):
                self.circ[k] = (sh.center[0], sh.center[1], sh.radius)
            else:
                self.kind[k] = 1
                verts.extend(sh.vertices)
            start.append(len(verts))
        self.verts = np.array(verts, dtype=float).reshape(-1, 2)
        self.start = np.array(start, dtype=np.int64)

    def distances(self, xy: np.ndarray, offsets: np.ndarray | None = None) -> np.ndarray:
        """(n, F) distances (m, 0 inside) from points xy (n, 2) to every footprint."""
        off = np.zeros((self.size, 2)) if offsets is None else np.ascontiguousarray(offsets, dtype=float)
        out = np.empty((xy.shape[0], self.size))
        _distances(np.ascontiguousarray(xy, dtype=float), self.kind, self.circ, self.verts,
                   self.start, off, out)
        return out


@njit(cache=True)
def _point_polygon_distance(px: float, py: float, verts: np.ndarray, a0: int, a1: int,
                            ox: float, oy: float) -> float:
    inside = True
    best = math.inf
    n = a1 - a0
    for i in range(n):
        ax, ay = verts[a0 + i, 0] + ox, verts[a0 + i, 1] + oy
        j = a0 + (i + 1) % n
        bx, by = verts[j, 0] + ox, verts[j, 1] + oy
        ex, ey = bx - ax, by - ay
        if ex * (py - ay) - ey * (px - ax) < 0.0:
            inside = False
        t = ((px - ax) * ex + (py - ay) * ey) / (ex * ex + ey * ey)
        t = min(max(t, 0.0), 1.0)
        best = min(best, math.hypot(ax + t * ex - px, ay + t * ey - py))
    return 0.0 if inside else best


@njit(cache=True)
def _distances(xy: np.ndarray, kind: np.ndarray, circ: np.ndarray, verts: np.ndarray,
               start: np.ndarray, off: np.ndarray, out: np.ndarray) -> None:
    for i in range(xy.shape[0]):
        px, py = xy[i, 0], xy[i, 1]
        for k in range(kind.shape[0]):
            if kind[k] == 0:
                d = math.hypot(px - circ[k, 0] - off[k, 0], py - circ[k, 1] - off[k, 1]) - circ[k, 2]
                out[i, k] = max(d, 0.0)
            else:
                out[i, k] = _point_polygon_distance(px, py, verts, start[k], start[k + 1],
                                                    off[k, 0], off[k, 1])
