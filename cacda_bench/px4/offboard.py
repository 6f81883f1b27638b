"""PX4's offboard input: mavlink_receiver's SET_POSITION_TARGET_LOCAL_NED handling (v1.14).

- accepted only for this system (or 0) and this component (or 0);
- frames MAV_FRAME_LOCAL_NED (1) and MAV_FRAME_BODY_NED (8) only; others rejected and counted;
- type_mask: a position, velocity or acceleration vector is used only if none of its three
  ignore bits is set; yaw unless bit 1024, yaw rate unless bit 2048; FORCE_SET with an
  acceleration is rejected, and so is a message that uses none of the three vectors (PX4 publishes
  no trajectory setpoint for it, so it keeps no offboard link alive);
- frame 8: velocity rotated by the current yaw only (vz stays NED down), acceleration by the
  full attitude, position forced to NaN;
- a used field that is NaN or infinite rejects the message (counted);
- every accepted message refreshes the offboard heartbeat behind COM_OF_LOSS_T.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from cacda_bench.px4.mathlib import quat_to_dcm

MAV_FRAME_LOCAL_NED = 1
MAV_FRAME_BODY_NED = 8
IGNORE_POS = 1 | 2 | 4
IGNORE_VEL = 8 | 16 | 32
IGNORE_ACC = 64 | 128 | 256
FORCE_SET = 512
IGNORE_YAW = 1024
IGNORE_YAW_RATE = 2048
VELOCITY_YAWRATE_MASK = 1479  # MAVSDK set_velocity_body / MAVROS velocity + yaw rate


@dataclass
class OffboardReceiver:
    """One vehicle's receiver; `setpoint` (11,) is its trajectory_setpoint (NED, NaN = unused)."""

    system_id: int
    component_id: int = 1
    setpoint: np.ndarray = field(default_factory=lambda: np.full(11, np.nan))
    last_time: float = -math.inf  # s, sim time of the last accepted message
    rejected: Counter[str] = field(default_factory=Counter)
    accepted: int = 0

    def handle(self, msg: Any, now: float, q_ned: np.ndarray) -> bool:
        """Process a pymavlink SET_POSITION_TARGET_LOCAL_NED; q_ned is the current attitude."""
        if msg.target_system not in (0, self.system_id):
            self.rejected["target_system"] += 1
            return False
        if msg.target_component not in (0, self.component_id):
            self.rejected["target_component"] += 1
            return False
        frame = int(msg.coordinate_frame)
        if frame not in (MAV_FRAME_LOCAL_NED, MAV_FRAME_BODY_NED):
            self.rejected["frame_unsupported"] += 1
            return False
        mask = int(msg.type_mask)
        use_pos = not mask & IGNORE_POS
        use_vel = not mask & IGNORE_VEL
        use_acc = not mask & IGNORE_ACC
        use_yaw = not mask & IGNORE_YAW
        use_rate = not mask & IGNORE_YAW_RATE
        if not (use_pos or use_vel or use_acc):  # PX4 publishes no trajectory setpoint for it
            self.rejected["nothing_used"] += 1
            return False
        if mask & FORCE_SET and use_acc:
            self.rejected["force_set_with_acceleration"] += 1
            return False
        used: list[float] = []
        if use_pos:
            used += [msg.x, msg.y, msg.z]
        if use_vel:
            used += [msg.vx, msg.vy, msg.vz]
        if use_acc:
            used += [msg.afx, msg.afy, msg.afz]
        if use_yaw:
            used.append(msg.yaw)
        if use_rate:
            used.append(msg.yaw_rate)
        if not all(math.isfinite(v) for v in used):
            self.rejected["non_finite"] += 1
            return False
        sp = np.full(11, np.nan)
        if frame == MAV_FRAME_LOCAL_NED:
            if use_pos:
                sp[0:3] = (msg.x, msg.y, msg.z)
            if use_vel:
                sp[3:6] = (msg.vx, msg.vy, msg.vz)
            if use_acc:
                sp[6:9] = (msg.afx, msg.afy, msg.afz)
        else:
            R = np.empty((3, 3))
            quat_to_dcm(q_ned, R)
            yaw = math.atan2(R[1, 0], R[0, 0])
            if use_vel:
                c, s = math.cos(yaw), math.sin(yaw)
                sp[3:6] = (c * msg.vx - s * msg.vy, s * msg.vx + c * msg.vy, msg.vz)
            if use_acc:
                sp[6:9] = R @ np.array([msg.afx, msg.afy, msg.afz])
        if use_yaw:
            sp[9] = msg.yaw
        if use_rate:
            sp[10] = msg.yaw_rate
        self.setpoint = sp
        self.last_time = now
        self.accepted += 1
        return True
