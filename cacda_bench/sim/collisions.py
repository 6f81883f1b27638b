"""Collision events as the paper's reward defines a collision (eq. 9, R_s = 0.5 m).

- UAV–UAV: horizontal centre distance <= 2 R_s;
- UAV–obstacle: horizontal distance from the UAV centre to the nearest point of a footprint
  (static or dynamic) <= R_s.
One event per entry into that state, per pair; UAVs fly on after a collision. Physical MuJoCo
contacts are counted beside them, also one per entry, per UAV and kind. Checked at the monitor
rate (50 Hz by default); distances are horizontal because the obstacles are extruded footprints
taller than the flight altitude and the paper's model is planar.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from cacda_bench.model.geometry import FootprintSet
from cacda_bench.model.scene import SceneSpec


@njit(cache=True)
def _pair_distances(xy: np.ndarray, limit: float, was_in: np.ndarray, d: np.ndarray) -> tuple[float, bool]:
    """Horizontal UAV–UAV centre distances into d (inf on the diagonal); the smallest, and
    whether any pair came within `limit` that was not within it before."""
    n = xy.shape[0]
    best = np.inf
    entered = False
    for i in range(n):
        d[i, i] = np.inf
        for j in range(i + 1, n):
            v = np.hypot(xy[i, 0] - xy[j, 0], xy[i, 1] - xy[j, 1])
            d[i, j] = v
            d[j, i] = v
            best = min(best, v)
            if v <= limit and not was_in[i, j]:
                entered = True
    return best, entered


@dataclass(frozen=True)
class CollisionEvent:
    time: float  # s
    kind: str  # "uav_uav" | "uav_obstacle" | "contact_uav" | "contact_world"
    uav: int
    other: int  # the other UAV, the obstacle index (dynamic ones after the static), or -1
    distance: float  # m, at detection (0 for contacts)


class CollisionMonitor:
    def __init__(self, scene: SceneSpec, r_s: float = 0.5):
        self.scene = scene
        self.r_s = r_s
        self.n = scene.n_uavs
        self.n_static = len(scene.obstacles)
        self.n_obs = self.n_static + len(scene.dynamic_obstacles)
        self.footprints = FootprintSet([o.shape for o in scene.obstacles]
                                       + [d.shape for d in scene.dynamic_obstacles])
        self._offsets = np.zeros((self.n_obs, 2))
        self.reset()

    def reset(self) -> None:
        self.events: list[CollisionEvent] = []
        self._in_uu = np.zeros((self.n, self.n), dtype=bool)
        self._d = np.empty((self.n, self.n))
        self._in_uo = np.zeros((self.n, self.n_obs), dtype=bool)
        self._in_contact = np.zeros((self.n, 2), dtype=bool)
        self.min_separation = np.inf  # m, UAV–UAV centre distance
        self.min_obstacle_distance = np.inf  # m

    def obstacle_distances(self, xy: np.ndarray, dyn_xy: np.ndarray) -> np.ndarray:
        """(n, n_obs) distances from UAV centres to every footprint."""
        self._offsets[self.n_static:] = dyn_xy
        return self.footprints.distances(xy, self._offsets)

    def update(self, t: float, xy: np.ndarray, dyn_xy: np.ndarray,
               contact_uav: np.ndarray, contact_world: np.ndarray) -> list[CollisionEvent]:
        """Check the state at time t; returns (and keeps) the new events."""
        new: list[CollisionEvent] = []
        xy = np.ascontiguousarray(xy, dtype=float)
        d = self._d if self._d.shape == (self.n, self.n) else np.empty((self.n, self.n))
        self._d = d
        sep, entered = _pair_distances(xy, 2.0 * self.r_s, self._in_uu, d)
        self.min_separation = min(self.min_separation, sep)
        if entered:
            inside = d <= 2.0 * self.r_s
            for i, j in zip(*np.nonzero(np.triu(inside & ~self._in_uu)), strict=True):
                new.append(CollisionEvent(t, "uav_uav", int(i), int(j), float(d[i, j])))
        np.less_equal(d, 2.0 * self.r_s, out=self._in_uu)
        if self.n_obs:
            od = self.obstacle_distances(xy, dyn_xy)
            self.min_obstacle_distance = min(self.min_obstacle_distance, float(od.min()))
            inside_o = od <= self.r_s
            if np.any(inside_o & ~self._in_uo):
                for i, k in zip(*np.nonzero(inside_o & ~self._in_uo), strict=True):
                    new.append(CollisionEvent(t, "uav_obstacle", int(i), int(k), float(od[i, k])))
            self._in_uo = inside_o
        if contact_uav.any() or contact_world.any() or self._in_contact.any():
            contacts = np.stack([contact_uav, contact_world], axis=1)
            for i, c in zip(*np.nonzero(contacts & ~self._in_contact), strict=True):
                new.append(CollisionEvent(t, "contact_uav" if c == 0 else "contact_world", int(i), -1, 0.0))
            self._in_contact = contacts
        self.events.extend(new)
        return new

    def counts(self) -> dict[str, int]:
        kinds = ("uav_uav", "uav_obstacle", "contact_uav", "contact_world")
        return {k: sum(e.kind == k for e in self.events) for k in kinds}

    def involved(self, i: int) -> int:
        """Events (eq. 9 kinds) in which UAV i took part."""
        return sum(1 for e in self.events if e.kind in ("uav_uav", "uav_obstacle")
                   and (e.uav == i or (e.kind == "uav_uav" and e.other == i)))
