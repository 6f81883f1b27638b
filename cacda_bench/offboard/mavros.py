"""MAVROS `setpoint_raw/local` semantics: a ROS body-frame (FLU) velocity and yaw rate turned
into the SET_POSITION_TARGET_LOCAL_NED that MAVROS sends (mavros/src/plugins/setpoint_raw.cpp).

For frame MAV_FRAME_BODY_NED (8): v_mav = (vx, −vy, −vz) (FLU → FRD) and yaw_rate_mav =
−yaw_rate_ros (ENU → NED). type_mask and frame pass through unchanged.
"""

from __future__ import annotations

from typing import Any

from pymavlink.dialects.v20 import common as mavlink

# MAVROS's setpoint_raw/local type_mask for a velocity and a yaw rate: position, acceleration and yaw
# ignored (the client's own constant: the autopilot's receiver is not imported on this side)
VELOCITY_YAWRATE_MASK = sum(getattr(mavlink, f"POSITION_TARGET_TYPEMASK_{k}_IGNORE")
                            for k in ("X", "Y", "Z", "AX", "AY", "AZ", "YAW"))
MAV_FRAME_BODY_NED = mavlink.MAV_FRAME_BODY_NED


def body_velocity_setpoint(vx: float, vy: float, vz: float, yaw_rate: float, *,
                           target_system: int, target_component: int = 1,
                           time_boot_ms: int = 0) -> Any:
    """MAVROS's message for a FLU body velocity (m/s, vz up) and an ENU yaw rate (rad/s, CCW)."""
    return mavlink.MAVLink_set_position_target_local_ned_message(
        time_boot_ms=time_boot_ms,
        target_system=target_system,
        target_component=target_component,
        coordinate_frame=MAV_FRAME_BODY_NED,
        type_mask=VELOCITY_YAWRATE_MASK,
        x=0.0, y=0.0, z=0.0,
        vx=vx, vy=-vy, vz=-vz,
        afx=0.0, afy=0.0, afz=0.0,
        yaw=0.0, yaw_rate=-yaw_rate,
    )
