"""The observation of eq. 5, declared once: o = [lidar (3, 512), goal (2), neighbor (2), velocity (2)].

- lidar: the last three LiDAR frames, m, oldest first, 270° FOV, 5 m range (max range on a miss);
- goal: goal position relative to the UAV in its body frame (x forward, y left), m;
- neighbor: nearest other UAV's relative position in the body frame (x forward, y left), m;
  (0, 0) when the scene has no other UAV; with a communication range R (ours, `saturate_neighbor`;
  the paper has none), a neighbour farther than R is reported at R in its own direction;
  with a goal floor F (ours, `floor_goal`; the paper has none), a goal nearer than F is reported at F
  in its own direction;
- velocity: [forward speed (body x, m/s), yaw rate (rad/s, CCW)].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cacda_bench.errors import UserInputError

LIDAR_FRAMES = 3
LIDAR_BEAMS = 512
LIDAR_RANGE = 5.0  # m, Hokuyo UST-05LX


@dataclass(frozen=True)
class ObsField:
    name: str
    shape: tuple[int, ...]
    low: float
    high: float
    unit: str


OBSERVATION_LAYOUT: tuple[ObsField, ...] = (
    ObsField("lidar", (LIDAR_FRAMES, LIDAR_BEAMS), 0.0, LIDAR_RANGE, "m"),
    ObsField("goal", (2,), -np.inf, np.inf, "m, body FLU"),
    ObsField("neighbor", (2,), -np.inf, np.inf, "m, body FLU"),
    ObsField("velocity", (2,), -np.inf, np.inf, "m/s, rad/s"),
)

ACTION_LOW = np.array([0.0, -1.0], dtype=np.float32)  # vx m/s, wz rad/s (eq. 6)
ACTION_HIGH = np.array([1.0, 1.0], dtype=np.float32)


def to_body(rel_world_xy: np.ndarray, yaw: float) -> np.ndarray:
    """World ENU xy offset -> body (forward, left) for a UAV of ENU heading yaw (rad)."""
    c, s = np.cos(yaw), np.sin(yaw)
    x, y = rel_world_xy[..., 0], rel_world_xy[..., 1]
    return np.stack([c * x + s * y, -s * x + c * y], axis=-1)


def check_comm_range(r: float | None, name: str) -> None:
    """A communication range's domain (None: unlimited, as the paper); `name` as the user wrote it."""
    if r is not None and not (isinstance(r, (int, float)) and math.isfinite(r) and r > 0.0):
        raise UserInputError(f"{name} {r}: expected a range > 0 m")


def saturate_neighbor(nb: np.ndarray, comm_range: float | None) -> np.ndarray:
    """Neighbour offsets (..., 2) m with every one farther than `comm_range` moved in along its own
    direction to that range (None: unchanged). Ours: the paper reports the nearest neighbour at any
    distance, and an actor trained where neighbours stand within a few metres steers on a far one as if
    it were close (experiments/transfer_gap/neighbour_range.md)."""
    if comm_range is None:
        return nb
    d = np.hypot(nb[..., 0], nb[..., 1])
    k = np.where(d > comm_range, comm_range / np.where(d > 0.0, d, 1.0), 1.0)
    return (nb * k[..., None]).astype(nb.dtype)


def check_goal_floor(f: float, name: str) -> None:
    """A goal floor's domain (0: off, as the paper); `name` as the user wrote it."""
    if not (isinstance(f, (int, float)) and math.isfinite(f) and f >= 0.0):
        raise UserInputError(f"{name} {f}: expected a distance >= 0 m (0: off)")


def floor_goal(goal: np.ndarray, floor: float) -> np.ndarray:
    """Goals (..., 2) in the body frame, each nearer than `floor` m moved out along its own direction
    to that distance (0: unchanged; a goal at the UAV stays (0, 0)); the ratio computed in float64,
    then applied in the goals' dtype. Ours: the goal enters the network in 10 m units, and the actors
    trained without it steer weakly within a few metres of their goals and circle them
    (experiments/transfer_gap/goal_capture_floor3.md)."""
    if floor <= 0.0:
        return goal
    d = np.hypot(goal[..., 0], goal[..., 1]).astype(float)
    scale = np.where((d > 0.0) & (d < floor), floor / np.where(d > 0.0, d, 1.0), 1.0)
    return goal * scale.astype(goal.dtype)[..., None]
