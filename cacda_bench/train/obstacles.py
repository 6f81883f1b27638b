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
occur (Sim2DConfig.goal_obstacles draws more such shapes, none left out, before the goals, in the
slots after the field's; Sim2DConfig.scatter_obstacles draws the field's own shapes about places spread
over the whole disc the UAVs cross instead of about the scene's). Leaving obstacles out varies the
field's density and, when the centre's disc is out, makes the UAVs cross in the open, as in scene 1 (a
stage-2 actor that met the centre's disc in every episode circles the centre of an open crossing in a
ring too tight for six UAVs: experiments/curriculum/README.md). No obstacle of an evaluation
scene is copied.

Moving obstacles (`Movers`): discs in the last slots of every environment's footprints that move
from a start towards an end at a speed from the episode's t = 0 and stop at the end, as the scenes'
dynamic obstacles do on the bench (model.scene.DynamicObstacle). A scene's own dynamic obstacles
(scenes 2-3's cylinders) are the same in every environment; random movers (ours; the paper's training
scenes have none, but scenes 2-3 each have a cylinder crossing the UAVs' paths at 1 m/s) are drawn
at every reset: a disc of radius U(MOVER_RADIUS) at speed U(MOVER_SPEED) on a straight line in a
random direction that passes a point uniform in the disc of half the starts' radius about their
centre (where the paths cross) at a time U(MOVER_MEET_TIME) after the start, and runs on
MOVER_RUN_ON beyond it; it starts at least LAYOUT_CLEARANCE plus its radius from every UAV.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from cacda_bench.model.geometry import Circle, Footprint, FootprintSet, Polygon, _distances
from cacda_bench.model.scene import DynamicObstacle

MAX_VERTS = 6  # vertex slots per obstacle of a random field
DROP_SHARE = 0.25  # of the scene's obstacles, left out of a random field
DISC_SHARE = 0.3  # of the random shapes
ABSENT = (1.0e6, 1.0e6, 0.0)  # a left-out obstacle: a point disc (x, y, r) m far out of every range
JITTER = 1.0  # m, radius of the disc within which a random obstacle's centre moves
DISC_RADIUS = (0.4, 1.2)  # m
POLY_RADIUS = (0.6, 2.0)  # m, the polygon's circumradius before the stretch
STRETCH = (0.25, 1.0)  # factor on one axis (0.25 with the largest radius: walls up to 4 m x 1 m)
MIN_GAP = 0.35  # rad, between neighbouring vertices on the circle
MOVER_RADIUS = (0.3, 0.7)  # m (scenes 2-3's cylinders: 0.5)
MOVER_SPEED = (0.5, 1.0)  # m/s (scenes 2-3's: 1; the UAVs fly at most 1)
MOVER_MEET_TIME = (5.0, 30.0)  # s after the start (stage 2's UAVs cross the field from ~9 s to ~30 s)
MOVER_RUN_ON = 40.0  # m beyond the meeting point, where the mover stops (out of the field)
MOVER_DRAWS = 1000  # draws before a mover's start clear of the UAVs is declared impossible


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
    def fixed(fs: FootprintSet, n_envs: int, slots: int = 0, movers: int = 0) -> EnvObstacles:
        """`n_envs` copies of the scene's footprints, with room for `slots` vertices per environment,
        then `movers` disc slots (absent until `Movers.place` puts them)."""
        v = max(slots, fs.verts.shape[0], 1)
        verts = np.zeros((n_envs, v, 2))
        verts[:, :fs.verts.shape[0]] = fs.verts

        def copies(a: np.ndarray) -> np.ndarray:
            return np.repeat(a[None], n_envs, axis=0)

        absent = np.broadcast_to(np.array(ABSENT), (movers, 3))
        return EnvObstacles(copies(np.append(fs.kind, np.zeros(movers, dtype=fs.kind.dtype))),
                            copies(np.vstack([fs.circ, absent])), verts,
                            copies(np.append(fs.start, np.full(movers, fs.start[-1]))),
                            copies(np.vstack([bounds(fs), absent])))

    def draw(self, e: int, at: np.ndarray, rng: np.random.Generator, first: int = 0,
             drop: bool = True) -> None:
        """Environment e's obstacles `first`.. redrawn: a random shape about each of the centres `at`
        (F, 2) m (module docstring), each left out by DROP_SHARE where `drop`; needs MAX_VERTS vertex
        slots per obstacle. The slots before `first` keep theirs (the field's, under the goal obstacles)."""
        n = int(self.start[e, first]) if first else 0
        for j in range(at.shape[0]):
            k = first + j
            r, phi = JITTER * math.sqrt(rng.uniform()), rng.uniform(0.0, 2.0 * math.pi)
            c = at[j] + r * np.array([math.cos(phi), math.sin(phi)])
            self.start[e, k] = n
            u = rng.uniform() if drop else DROP_SHARE + (1.0 - DROP_SHARE) * rng.uniform()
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
        self.start[e, first + at.shape[0]:] = n  # and the movers' slots after them: discs, no vertices

    def distances(self, e: int, xy: np.ndarray, slots: int | None = None) -> np.ndarray:
        """(n,) m: the distance from each point of xy (n, 2) to environment e's nearest footprint among
        its first `slots` (all: None) (0 inside one; inf without obstacles)."""
        f = self.kind.shape[1] if slots is None else slots
        if f == 0:
            return np.full(xy.shape[0], math.inf)
        out = np.empty((xy.shape[0], f))
        _distances(np.ascontiguousarray(xy, dtype=float), self.kind[e, :f], self.circ[e, :f], self.verts[e],
                   self.start[e, :f + 1], np.zeros((f, 2)), out)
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


@dataclass
class Movers:
    """Discs that move from `start` towards `end` at `speed` from an episode's t = 0 and stop at `end`
    (model.scene.DynamicObstacle's law): slots first.. of an EnvObstacles, per environment. The first
    `fixed` of them are the scene's dynamic obstacles, the rest random (module docstring)."""

    first: int
    fixed: int
    start: np.ndarray  # (E, D, 2) m
    end: np.ndarray  # (E, D, 2) m
    speed: np.ndarray  # (E, D) m/s
    radius: np.ndarray  # (E, D) m

    @staticmethod
    def of_scene(dynamic: Sequence[DynamicObstacle], n_random: int, n_envs: int, first: int) -> Movers:
        """The scene's dynamic obstacles in every environment, then `n_random` random movers (drawn by
        `draw`). Raises ValueError for a dynamic obstacle that is not a disc."""
        n = len(dynamic) + n_random
        m = Movers(first, len(dynamic), np.zeros((n_envs, n, 2)), np.zeros((n_envs, n, 2)),
                   np.zeros((n_envs, n)), np.zeros((n_envs, n)))
        for k, d in enumerate(dynamic):
            if not isinstance(d.shape, Circle):
                raise ValueError(f"dynamic_obstacles[{k}]: the 2-D trainer moves discs only, not "
                                 f"{type(d.shape).__name__.lower()}s")
            m.start[:, k], m.end[:, k] = d.start, d.end
            m.speed[:, k], m.radius[:, k] = d.speed, d.shape.radius
        return m

    @property
    def size(self) -> int:
        return self.speed.shape[1]

    def draw(self, e: int, starts: np.ndarray, rng: np.random.Generator, clearance: float) -> None:
        """Environment e's random movers drawn anew for UAVs starting at `starts` (N, 2) m (none:
        nothing drawn)."""
        centre = starts.mean(axis=0)
        reach = 0.5 * float(np.max(np.hypot(*(starts - centre).T)))
        for k in range(self.fixed, self.size):
            for _ in range(MOVER_DRAWS):
                r, v = rng.uniform(*MOVER_RADIUS), rng.uniform(*MOVER_SPEED)
                rho, phi = reach * math.sqrt(rng.uniform()), rng.uniform(0.0, 2.0 * math.pi)
                meet = centre + rho * np.array([math.cos(phi), math.sin(phi)])
                th = rng.uniform(0.0, 2.0 * math.pi)
                u = np.array([math.cos(th), math.sin(th)])
                a = meet - u * v * rng.uniform(*MOVER_MEET_TIME)
                if np.min(np.hypot(*(starts - a).T)) >= clearance + r:
                    self.start[e, k], self.end[e, k] = a, meet + MOVER_RUN_ON * u
                    self.speed[e, k], self.radius[e, k] = v, r
                    break
            else:
                raise ValueError(f"no moving obstacle's start in {MOVER_DRAWS} draws keeps {clearance} m "
                                 "from every UAV's start")

    def positions(self, t: np.ndarray) -> np.ndarray:
        """(E, D, 2) m: the centres at times t (E,) s after each environment's start."""
        seg = self.end - self.start
        length = np.hypot(seg[..., 0], seg[..., 1])
        run = np.maximum(t, 0.0)[:, None] * self.speed
        frac = np.clip(run / np.where(length > 0.0, length, 1.0), 0.0, 1.0)
        return self.start + seg * np.where(length > 0.0, frac, 0.0)[..., None]

    def place(self, ob: EnvObstacles, t: np.ndarray) -> None:
        """Every environment's movers put where they are at times t (E,) s."""
        c = self.positions(t)
        sl = slice(self.first, self.first + self.size)
        ob.circ[:, sl, :2] = ob.bound[:, sl, :2] = c
        ob.circ[:, sl, 2] = ob.bound[:, sl, 2] = self.radius

    def state_dict(self) -> dict[str, np.ndarray]:
        return {f"mover_{k}": getattr(self, k).copy() for k in ("start", "end", "speed", "radius")}

    def load_state_dict(self, d: dict) -> None:
        for k in ("start", "end", "speed", "radius"):
            getattr(self, k)[...] = d[f"mover_{k}"]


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
