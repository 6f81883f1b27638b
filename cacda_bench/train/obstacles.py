"""The 2-D trainer's obstacle footprints, one set per environment, and random obstacle fields.

Every environment of a `Sim2D` holds its own packed footprints (`EnvObstacles`: the arrays of
`model.geometry.FootprintSet` with a leading environment axis), so that a stage may redraw its
obstacle field at every reset. In a fixed field every environment holds a copy of the scene's.

Random fields (ours; the paper trains in its one stage-2 field, whose Fig. 3(b) shows "black
objects of various shapes"; our reconstruction of it has discs and squares only): at every reset each
of the scene's obstacles is left out (DROP_SHARE of them) or keeps its place up to a jitter and gets
a new shape, a disc (DISC_SHARE of the rest) or a convex polygon of 3 to MAX_VERTS vertices: points
on a circle at random angles (in convex position, no two closer than MIN_GAP rad), stretched along
one axis and turned at random, so that triangles, walls, diamonds and pentagons of many sizes all
occur. Leaving obstacles out varies the field's density and, when the centre's disc is out, makes the
UAVs cross in the open, as in scene 1 (a stage-2 actor that met the centre's disc in every episode
circles the centre of an open crossing in a ring too tight for six UAVs:
experiments/curriculum/README.md, session 12). No obstacle of an evaluation scene is copied.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cacda_bench.model.geometry import Circle, Footprint, FootprintSet, Polygon, _distances

MAX_VERTS = 6  # vertex slots per obstacle of a random field
DROP_SHARE = 0.25  # of the scene's obstacles, left out of a random field
DISC_SHARE = 0.3  # of the random shapes
ABSENT = (1.0e6, 1.0e6, 0.0)  # a left-out obstacle: a point disc (x, y, r) m far out of every range
JITTER = 1.0  # m, radius of the disc within which a random obstacle's centre moves
DISC_RADIUS = (0.4, 1.2)  # m
POLY_RADIUS = (0.6, 2.0)  # m, the polygon's circumradius before the stretch
STRETCH = (0.25, 1.0)  # factor on one axis (0.25 with the largest radius: walls up to 4 m x 1 m)
MIN_GAP = 0.35  # rad, between neighbouring vertices on the circle


def centres(fs: FootprintSet) -> np.ndarray:
    """(F, 2) m: each footprint's centre (a circle's; a polygon's vertex mean)."""
    out = np.zeros((fs.size, 2))
    for k in range(fs.size):
        out[k] = fs.circ[k, :2] if fs.kind[k] == 0 else fs.verts[fs.start[k]:fs.start[k + 1]].mean(axis=0)
    return out


def bounds(fs: FootprintSet) -> np.ndarray:
    """(F, 3) m: each footprint's bounding circle (centre, radius), for range culling."""
    return np.array([_bound(fs.kind[k], fs.circ[k], fs.verts[fs.start[k]:fs.start[k + 1]])
                     for k in range(fs.size)]).reshape(fs.size, 3)


def _bound(kind: int, circ: np.ndarray, verts: np.ndarray) -> tuple[float, float, float]:
    """A footprint's bounding circle (centre, radius), for range culling."""
    if kind == 0:
        return float(circ[0]), float(circ[1]), float(circ[2])
    c = verts.mean(axis=0)
    return float(c[0]), float(c[1]), float(np.max(np.hypot(*(verts - c).T)))


@dataclass
class EnvObstacles:
    """Packed footprints per environment: kind (E, F) 0 circle / 1 polygon, circ (E, F, 3) centre
    and radius in m, verts (E, V, 2) m with polygon k of environment e at
    verts[e, start[e, k]:start[e, k + 1]] counter-clockwise, bound (E, F, 3) bounding circles."""

    kind: np.ndarray
    circ: np.ndarray
    verts: np.ndarray
    start: np.ndarray
    bound: np.ndarray

    @staticmethod
    def fixed(fs: FootprintSet, n_envs: int, slots: int = 0) -> EnvObstacles:
        """`n_envs` copies of the scene's footprints, with room for `slots` vertices per environment."""
        v = max(slots, fs.verts.shape[0], 1)
        verts = np.zeros((n_envs, v, 2))
        verts[:, :fs.verts.shape[0]] = fs.verts

        def copies(a: np.ndarray) -> np.ndarray:
            return np.repeat(a[None], n_envs, axis=0)

        return EnvObstacles(copies(fs.kind), copies(fs.circ), verts, copies(fs.start), copies(bounds(fs)))

    def draw(self, e: int, at: np.ndarray, rng: np.random.Generator) -> None:
        """Environment e's field redrawn: a random shape about each of the centres `at` (F, 2) m
        (module docstring); needs MAX_VERTS vertex slots per obstacle."""
        n = 0
        for k in range(at.shape[0]):
            r, phi = JITTER * math.sqrt(rng.uniform()), rng.uniform(0.0, 2.0 * math.pi)
            c = at[k] + r * np.array([math.cos(phi), math.sin(phi)])
            self.start[e, k] = n
            u = rng.uniform()
            if u < DROP_SHARE:
                self.kind[e, k] = 0
                self.circ[e, k] = self.bound[e, k] = ABSENT
                continue
            if u < DROP_SHARE + (1.0 - DROP_SHARE) * DISC_SHARE:
                self.kind[e, k] = 0
                self.circ[e, k] = (c[0], c[1], rng.uniform(*DISC_RADIUS))
                self.bound[e, k] = self.circ[e, k]
                continue
            pts = random_convex_polygon(rng) + c
            self.kind[e, k] = 1
            self.circ[e, k] = 0.0
            self.verts[e, n:n + len(pts)] = pts
            n += len(pts)
            self.bound[e, k] = _bound(1, self.circ[e, k], pts)
        self.start[e, at.shape[0]] = n

    def distances(self, e: int, xy: np.ndarray) -> np.ndarray:
        """(n,) m: the distance from each point of xy (n, 2) to environment e's nearest footprint
        (0 inside one; inf without obstacles)."""
        f = self.kind.shape[1]
        if f == 0:
            return np.full(xy.shape[0], math.inf)
        out = np.empty((xy.shape[0], f))
        _distances(np.ascontiguousarray(xy, dtype=float), self.kind[e], self.circ[e], self.verts[e],
                   self.start[e], np.zeros((f, 2)), out)
        return out.min(axis=1)

    def present(self, e: int) -> np.ndarray:
        """(F,) bool: which of the scene's obstacles environment e's field holds."""
        return ~((self.kind[e] == 0) & (self.circ[e, :, 0] == ABSENT[0]))

    def footprints(self, e: int) -> list[Footprint]:
        """The obstacles present in environment e's field, as footprint objects (plots, records, tests)."""
        out: list[Footprint] = []
        for k in np.flatnonzero(self.present(e)):
            if self.kind[e, k] == 0:
                cx, cy, r = (float(x) for x in self.circ[e, k])
                out.append(Circle((cx, cy), r))
            else:
                v = self.verts[e, self.start[e, k]:self.start[e, k + 1]]
                out.append(Polygon(tuple((float(x), float(y)) for x, y in v)))
        return out

    def state_dict(self) -> dict[str, np.ndarray]:
        return {f"obst_{k}": getattr(self, k).copy() for k in ("kind", "circ", "verts", "start", "bound")}

    def load_state_dict(self, d: dict) -> None:
        for k in ("kind", "circ", "verts", "start", "bound"):
            getattr(self, k)[...] = d[f"obst_{k}"]


def random_convex_polygon(rng: np.random.Generator) -> np.ndarray:
    """(n, 2) m, 3 <= n <= MAX_VERTS, counter-clockwise about the origin: points on a circle of
    radius U(POLY_RADIUS) at sorted random angles at least MIN_GAP apart (a convex polygon), stretched
    by U(STRETCH) along y and turned by U(0, 2 pi) (an affine map keeps it convex and its orientation)."""
    n = int(rng.integers(3, MAX_VERTS + 1))
    while True:
        a = np.sort(rng.uniform(0.0, 2.0 * math.pi, n))
        if np.min(np.diff(np.append(a, a[0] + 2.0 * math.pi))) >= MIN_GAP:
            break
    pts = rng.uniform(*POLY_RADIUS) * np.stack([np.cos(a), np.sin(a) * rng.uniform(*STRETCH)], axis=1)
    th = rng.uniform(0.0, 2.0 * math.pi)
    rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
    return pts @ rot.T
