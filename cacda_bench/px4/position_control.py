"""mc_pos_control's PositionControl and ControlMath (PX4 v1.14), compiled.

Frames: NED world, thrust normalized (|T| = 1 is every motor at full). NaN in a setpoint
component means "not controlled", as in PX4's `trajectory_setpoint`.

Array layouts (named offsets below, used by the cascade and the tests alike):
- setpoint `sp` (11,): position (3) m, velocity (3) m/s, acceleration (3) m/s², yaw rad,
  yawspeed rad/s;
- state `st` (10,): position (3), velocity (3), filtered acceleration (3), yaw;
- configuration `cfg` (22,): gains, limits and hover thrust, filled by `make_config`;
- output `out` (16,): executed velocity setpoint (3), acceleration setpoint (3), thrust vector (3),
  yaw setpoint, yawspeed setpoint, q_d (4), collective thrust (thrust_body[2], ≤ 0).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cacda_bench.px4.mathlib import (
    FLT_EPSILON,
    ONE_G,
    cross3,
    dcm_to_quat,
    dot3,
    isfinite3,
    norm3,
)

# setpoint layout
SP_POS, SP_VEL, SP_ACC, SP_YAW, SP_YAWSPEED, SP_SIZE = 0, 3, 6, 9, 10, 11
# state layout
ST_POS, ST_VEL, ST_ACC, ST_YAW, ST_SIZE = 0, 3, 6, 9, 10
# configuration layout
(C_KP_POS, C_KP_VEL, C_KI_VEL, C_KD_VEL) = (0, 3, 6, 9)
(C_VEL_H, C_VEL_UP, C_VEL_DN, C_THR_MIN, C_THR_MAX, C_THR_XY_MARG, C_TILT, C_HOVER) = range(12, 20)
C_SIZE = 20
# output layout
O_VEL, O_ACC, O_THR, O_YAW, O_YAWSPEED, O_QD, O_THRUST_BODY_Z, O_SIZE = 0, 3, 6, 9, 10, 11, 15, 16


def make_config(
    kp_pos: tuple[float, float, float],
    kp_vel: tuple[float, float, float],
    ki_vel: tuple[float, float, float],
    kd_vel: tuple[float, float, float],
    vel_horizontal: float,
    vel_up: float,
    vel_down: float,
    thr_min: float,
    thr_max: float,
    thr_xy_margin: float,
    tilt_max: float,
    hover_thrust: float,
) -> np.ndarray:
    """A PositionControl configuration (PX4's setters); tilt in rad, thrust normalized."""
    cfg = np.empty(C_SIZE)
    cfg[C_KP_POS:C_KP_POS + 3] = kp_pos
    cfg[C_KP_VEL:C_KP_VEL + 3] = kp_vel
    cfg[C_KI_VEL:C_KI_VEL + 3] = ki_vel
    cfg[C_KD_VEL:C_KD_VEL + 3] = kd_vel
    cfg[C_VEL_H], cfg[C_VEL_UP], cfg[C_VEL_DN] = vel_horizontal, vel_up, vel_down
    cfg[C_THR_MIN], cfg[C_THR_MAX], cfg[C_THR_XY_MARG] = thr_min, thr_max, thr_xy_margin
    cfg[C_TILT], cfg[C_HOVER] = tilt_max, hover_thrust
    return cfg


@njit(cache=True)
def _add_if_not_nan(v: float, add: float) -> float:
    if math.isfinite(v):
        return v + add if math.isfinite(add) else v
    return add


@njit(cache=True)
def constrain_xy(v0x: float, v0y: float, v1x: float, v1y: float, vmax: float) -> tuple[float, float]:
    """ControlMath::constrainXY: v0 + v1 limited to vmax, giving v0 priority."""
    sx, sy = v0x + v1x, v0y + v1y
    if math.hypot(sx, sy) <= vmax:
        return sx, sy
    n0 = math.hypot(v0x, v0y)
    if n0 >= vmax:
        return v0x / n0 * vmax, v0y / n0 * vmax
    if math.hypot(v1x - v0x, v1y - v0y) < 0.001:
        return v0x / n0 * vmax, v0y / n0 * vmax
    n1 = math.hypot(v1x, v1y)
    if n0 < 0.001:
        return v1x / n1 * vmax, v1y / n1 * vmax
    u1x, u1y = v1x / n1, v1y / n1
    m = u1x * v0x + u1y * v0y
    c = v0x * v0x + v0y * v0y - vmax * vmax
    s = -m + math.sqrt(m * m - c)
    return v0x + u1x * s, v0y + u1y * s


@njit(cache=True)
def limit_tilt(body: np.ndarray, max_angle: float) -> None:
    """ControlMath::limitTilt against world z = (0, 0, 1), in place on a unit vector."""
    dot = body[2]
    angle = min(math.acos(max(-1.0, min(1.0, dot))), max_angle)
    rx, ry, rz = body[0], body[1], body[2] - dot
    n2 = rx * rx + ry * ry + rz * rz
    if n2 < FLT_EPSILON:
        rx = 1.0
    n = math.sqrt(rx * rx + ry * ry + rz * rz)
    c, s = math.cos(angle), math.sin(angle)
    body[0] = s * rx / n
    body[1] = s * ry / n
    body[2] = c + s * rz / n


@njit(cache=True)
def bodyz_to_attitude(body_z: np.ndarray, yaw_sp: float, q_out: np.ndarray) -> None:
    """ControlMath::bodyzToAttitude: desired attitude from a body z axis and a yaw (in place)."""
    if dot3(body_z, body_z) < FLT_EPSILON:
        body_z[2] = 1.0
    n = norm3(body_z)
    for i in range(3):
        body_z[i] /= n
    y_c = np.array([-math.sin(yaw_sp), math.cos(yaw_sp), 0.0])
    body_x = np.empty(3)
    cross3(y_c, body_z, body_x)
    if body_z[2] < 0.0:
        for i in range(3):
            body_x[i] = -body_x[i]
    if abs(body_z[2]) < 0.000001:
        body_x[0], body_x[1], body_x[2] = 0.0, 0.0, 1.0
    n = norm3(body_x)
    for i in range(3):
        body_x[i] /= n
    body_y = np.empty(3)
    cross3(body_z, body_x, body_y)
    R = np.empty((3, 3))
    for i in range(3):
        R[i, 0] = body_x[i]
        R[i, 1] = body_y[i]
        R[i, 2] = body_z[i]
    dcm_to_quat(R, q_out)


@njit(cache=True)
def input_valid(sp: np.ndarray, st: np.ndarray) -> bool:
    """PositionControl::_inputValid: a setpoint per axis, xy in pairs, finite controlled states."""
    valid = True
    for i in range(3):
        valid = valid and (math.isfinite(sp[SP_POS + i]) or math.isfinite(sp[SP_VEL + i])
                           or math.isfinite(sp[SP_ACC + i]))
    for base in (SP_POS, SP_VEL, SP_ACC):
        valid = valid and (math.isfinite(sp[base]) == math.isfinite(sp[base + 1]))
    for i in range(3):
        if math.isfinite(sp[SP_POS + i]):
            valid = valid and math.isfinite(st[ST_POS + i])
        if math.isfinite(sp[SP_VEL + i]):
            valid = valid and math.isfinite(st[ST_VEL + i]) and math.isfinite(st[ST_ACC + i])
    return valid


@njit(cache=True)
def _acceleration_control(acc_sp: np.ndarray, cfg: np.ndarray, thr_sp: np.ndarray) -> None:
    """_accelerationControl: thrust vector from the acceleration setpoint (decoupled z, v1.14)."""
    body_z = np.array([-acc_sp[0], -acc_sp[1], ONE_G])
    n = norm3(body_z)
    for i in range(3):
        body_z[i] /= n
    limit_tilt(body_z, cfg[C_TILT])
    hover = cfg[C_HOVER]
    collective = acc_sp[2] * (hover / ONE_G) - hover
    collective /= body_z[2]
    collective = min(collective, -cfg[C_THR_MIN])
    for i in range(3):
        thr_sp[i] = body_z[i] * collective


@njit(cache=True)
def update(sp: np.ndarray, st: np.ndarray, cfg: np.ndarray, vel_int: np.ndarray,
           out: np.ndarray, dt: float) -> bool:
    """PositionControl::update(dt) followed by getAttitudeSetpoint. Returns PX4's validity flag.

    `vel_int` (3,) is the velocity integrator (m/s²), updated in place.
    """
    valid = input_valid(sp, st)
    vel_sp = out[O_VEL:O_VEL + 3]
    acc_sp = out[O_ACC:O_ACC + 3]
    thr_sp = out[O_THR:O_THR + 3]
    for i in range(3):
        vel_sp[i] = sp[SP_VEL + i]
        acc_sp[i] = sp[SP_ACC + i]
    yaw_sp, yawspeed_sp = sp[SP_YAW], sp[SP_YAWSPEED]
    if valid:
        # _positionControl
        vpos = np.empty(3)
        for i in range(3):
            vpos[i] = (sp[SP_POS + i] - st[ST_POS + i]) * cfg[C_KP_POS + i]
            vel_sp[i] = _add_if_not_nan(vel_sp[i], vpos[i])
            if not math.isfinite(vpos[i]):
                vpos[i] = 0.0
        vel_sp[0], vel_sp[1] = constrain_xy(vpos[0], vpos[1], vel_sp[0] - vpos[0],
                                            vel_sp[1] - vpos[1], cfg[C_VEL_H])
        vel_sp[2] = min(max(vel_sp[2], -cfg[C_VEL_UP]), cfg[C_VEL_DN])
        _velocity_control(st, cfg, vel_int, vel_sp, acc_sp, thr_sp, dt)
        if not math.isfinite(yawspeed_sp):
            yawspeed_sp = 0.0
        if not math.isfinite(yaw_sp):
            yaw_sp = st[ST_YAW]
    out[O_YAW] = yaw_sp
    out[O_YAWSPEED] = yawspeed_sp
    ok = valid and isfinite3(acc_sp) and isfinite3(thr_sp)
    if ok:
        # thrustToAttitude
        body_z = np.array([-thr_sp[0], -thr_sp[1], -thr_sp[2]])
        bodyz_to_attitude(body_z, yaw_sp, out[O_QD:O_QD + 4])
        out[O_THRUST_BODY_Z] = -norm3(thr_sp)
    return ok


@njit(cache=True)
def _velocity_control(st: np.ndarray, cfg: np.ndarray, vel_int: np.ndarray, vel_sp: np.ndarray,
                      acc_sp: np.ndarray, thr_sp: np.ndarray, dt: float) -> None:
    """_velocityControl: PID to acceleration, thrust, saturation, anti-windup, integration."""
    vel_int[2] = min(max(vel_int[2], -ONE_G), ONE_G)
    err = np.empty(3)
    for i in range(3):
        err[i] = vel_sp[i] - st[ST_VEL + i]
        acc_vel = err[i] * cfg[C_KP_VEL + i] + vel_int[i] - st[ST_ACC + i] * cfg[C_KD_VEL + i]
        acc_sp[i] = _add_if_not_nan(acc_sp[i], acc_vel)
    _acceleration_control(acc_sp, cfg, thr_sp)
    thr_min, thr_max = cfg[C_THR_MIN], cfg[C_THR_MAX]
    if (thr_sp[2] >= -thr_min and err[2] >= 0.0) or (thr_sp[2] <= -thr_max and err[2] <= 0.0):
        err[2] = 0.0
    # vertical priority, keeping a horizontal margin
    xy_norm = math.hypot(thr_sp[0], thr_sp[1])
    thr_max2 = thr_max * thr_max
    allocated_h = min(xy_norm, cfg[C_THR_XY_MARG])
    thr_sp[2] = max(thr_sp[2], -math.sqrt(thr_max2 - allocated_h * allocated_h))
    xy_max2 = thr_max2 - thr_sp[2] * thr_sp[2]
    xy_max = math.sqrt(xy_max2) if xy_max2 > 0.0 else 0.0
    if xy_norm > xy_max:
        thr_sp[0] = thr_sp[0] / xy_norm * xy_max
        thr_sp[1] = thr_sp[1] / xy_norm * xy_max
    # tracking anti-reset windup, horizontal (Rundqwist 1990), only while saturated
    k = ONE_G / cfg[C_HOVER]
    prod_x, prod_y = thr_sp[0] * k, thr_sp[1] * k
    lim_x, lim_y = acc_sp[0], acc_sp[1]
    if acc_sp[0] ** 2 + acc_sp[1] ** 2 > prod_x ** 2 + prod_y ** 2:
        lim_x, lim_y = prod_x, prod_y
    arw = 2.0 / cfg[C_KP_VEL]
    err[0] -= arw * (acc_sp[0] - lim_x)
    err[1] -= arw * (acc_sp[1] - lim_y)
    for i in range(3):
        if not math.isfinite(err[i]):
            err[i] = 0.0
        vel_int[i] += err[i] * cfg[C_KI_VEL + i] * dt


@njit(cache=True)
def update_hover_thrust(vel_int: np.ndarray, acc_sp_z: float, hover_old: float,
                        hover_new: float) -> None:
    """PositionControl::updateHoverThrust: bump the z integrator so thrust stays continuous."""
    vel_int[2] += (acc_sp_z - ONE_G) * hover_old / hover_new + ONE_G - acc_sp_z
