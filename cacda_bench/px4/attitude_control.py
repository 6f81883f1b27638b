"""mc_att_control's AttitudeControl (PX4 v1.14): tilt-prioritized quaternion law, compiled.

Brescianini et al.'s reduced-attitude law with the yaw weight MC_YAW_WEIGHT, the yaw-rate
feed-forward about world z, and rate limits. Frames: q and q_d rotate FRD body into NED world;
the returned rates are FRD body rates, rad/s.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cacda_bench.px4.mathlib import (
    quat_canonicalize,
    quat_dcm_z,
    quat_from_two_vectors,
    quat_inv,
    quat_mul,
)


def make_gains(roll_p: float, pitch_p: float, yaw_p: float, yaw_weight: float) -> np.ndarray:
    """setProportionalGain: (kp_roll, kp_pitch, kp_yaw / w, w) with w clamped to [0, 1]."""
    w = min(max(yaw_weight, 0.0), 1.0)
    kyaw = yaw_p / w if w > 1e-4 else yaw_p
    return np.array([roll_p, pitch_p, kyaw, w])


@njit(cache=True)
def update(q: np.ndarray, q_d: np.ndarray, yawspeed_sp: float, gains: np.ndarray,
           rate_limit: np.ndarray, rates_out: np.ndarray) -> None:
    """AttitudeControl::update: body-rate setpoint (3,) rad/s from attitude q towards q_d."""
    e_z = np.empty(3)
    e_z_d = np.empty(3)
    quat_dcm_z(q, e_z)
    quat_dcm_z(q_d, e_z_d)
    qd_red = np.empty(4)
    quat_from_two_vectors(e_z, e_z_d, qd_red)
    if abs(qd_red[1]) > 1.0 - 1e-5 or abs(qd_red[2]) > 1.0 - 1e-5:
        qd_red[:] = q_d
    else:
        tmp = np.empty(4)
        quat_mul(qd_red, q, tmp)
        qd_red[:] = tmp
    inv = np.empty(4)
    quat_inv(qd_red, inv)
    q_mix = np.empty(4)
    quat_mul(inv, q_d, q_mix)
    quat_canonicalize(q_mix)
    q_mix[0] = min(max(q_mix[0], -1.0), 1.0)
    q_mix[3] = min(max(q_mix[3], -1.0), 1.0)
    w = gains[3]
    yaw_part = np.array([math.cos(w * math.acos(q_mix[0])), 0.0, 0.0,
                         math.sin(w * math.asin(q_mix[3]))])
    qd = np.empty(4)
    quat_mul(qd_red, yaw_part, qd)
    quat_inv(q, inv)
    qe = np.empty(4)
    quat_mul(inv, qd, qe)
    quat_canonicalize(qe)
    for i in range(3):
        rates_out[i] = 2.0 * qe[i + 1] * gains[i]
    if math.isfinite(yawspeed_sp):
        zb = np.empty(3)
        quat_dcm_z(inv, zb)  # world z in body coordinates
        for i in range(3):
            rates_out[i] += zb[i] * yawspeed_sp
    for i in range(3):
        rates_out[i] = min(max(rates_out[i], -rate_limit[i]), rate_limit[i])
