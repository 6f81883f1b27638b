"""The observation of eq. 5, declared once: o = [lidar (3, 512), goal (2), neighbor (2), velocity (2)].

- lidar: the last three LiDAR frames, m, oldest first, 270° FOV, 5 m range (max range on a miss);
- goal: goal position relative to the UAV in its body frame (x forward, y left), m;
- neighbor: nearest other UAV's relative position in the body frame (x forward, y left), m;
  (0, 0) when the scene has no other UAV;
- velocity: [forward speed (body x, m/s), yaw rate (rad/s, CCW)].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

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
