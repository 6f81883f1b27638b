"""Small compiled vector and quaternion helpers, ported from PX4's matrix library semantics.

Quaternions are Hamilton, (w, x, y, z), and rotate body vectors into the world frame, as PX4's
`Quatf` and MuJoCo's `xquat` do. All functions are `numba.njit` and take float64 arrays.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

FLT_EPSILON = 1.1920929e-07  # PX4 compares against float32 epsilon
ONE_G = 9.80665  # m/s^2, PX4 CONSTANTS_ONE_G


@njit(cache=True)
def isfinite3(v: np.ndarray) -> bool:
    return math.isfinite(v[0]) and math.isfinite(v[1]) and math.isfinite(v[2])


@njit(cache=True)
def norm3(v: np.ndarray) -> float:
    return math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])


@njit(cache=True)
def dot3(a: np.ndarray, b: np.ndarray) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@njit(cache=True)
def cross3(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    x = a[1] * b[2] - a[2] * b[1]
    y = a[2] * b[0] - a[0] * b[2]
    z = a[0] * b[1] - a[1] * b[0]
    out[0] = x
    out[1] = y
    out[2] = z


@njit(cache=True)
def quat_mul(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """out = a ⊗ b (out may alias neither input)."""
    out[0] = a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3]
    out[1] = a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2]
    out[2] = a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1]
    out[3] = a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]


@njit(cache=True)
def quat_inv(q: np.ndarray, out: np.ndarray) -> None:
    """Inverse of a unit quaternion (its conjugate)."""
    out[0] = q[0]
    out[1] = -q[1]
    out[2] = -q[2]
    out[3] = -q[3]


@njit(cache=True)
def quat_normalize(q: np.ndarray) -> None:
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    for i in range(4):
        q[i] /= n


@njit(cache=True)
def quat_canonicalize(q: np.ndarray) -> None:
    """Make the first non-negligible component positive (PX4 `Quaternion::canonicalize`)."""
    for i in range(4):
        if abs(q[i]) > FLT_EPSILON:
            if q[i] < 0.0:
                for j in range(4):
                    q[j] = -q[j]
            return


@njit(cache=True)
def quat_dcm_z(q: np.ndarray, out: np.ndarray) -> None:
    """Third column of the rotation matrix of q: the body z axis in the world frame."""
    a, b, c, d = q[0], q[1], q[2], q[3]
    out[0] = 2.0 * (a * c + b * d)
    out[1] = 2.0 * (c * d - a * b)
    out[2] = a * a - b * b - c * c + d * d


@njit(cache=True)
def quat_to_dcm(q: np.ndarray, R: np.ndarray) -> None:
    a, b, c, d = q[0], q[1], q[2], q[3]
    aa, bb, cc, dd = a * a, b * b, c * c, d * d
    R[0, 0] = aa + bb - cc - dd
    R[0, 1] = 2.0 * (b * c - a * d)
    R[0, 2] = 2.0 * (a * c + b * d)
    R[1, 0] = 2.0 * (b * c + a * d)
    R[1, 1] = aa - bb + cc - dd
    R[1, 2] = 2.0 * (c * d - a * b)
    R[2, 0] = 2.0 * (b * d - a * c)
    R[2, 1] = 2.0 * (a * b + c * d)
    R[2, 2] = aa - bb - cc + dd


@njit(cache=True)
def dcm_to_quat(R: np.ndarray, q: np.ndarray) -> None:
    """PX4 `Quaternion(const Dcm&)`: the numerically stable branch by the largest diagonal."""
    t = R[0, 0] + R[1, 1] + R[2, 2]
    if t > 0.0:
        t = math.sqrt(1.0 + t)
        q[0] = 0.5 * t
        t = 0.5 / t
        q[1] = (R[2, 1] - R[1, 2]) * t
        q[2] = (R[0, 2] - R[2, 0]) * t
        q[3] = (R[1, 0] - R[0, 1]) * t
    elif R[0, 0] > R[1, 1] and R[0, 0] > R[2, 2]:
        t = math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q[1] = 0.5 * t
        t = 0.5 / t
        q[0] = (R[2, 1] - R[1, 2]) * t
        q[2] = (R[1, 0] + R[0, 1]) * t
        q[3] = (R[0, 2] + R[2, 0]) * t
    elif R[1, 1] > R[2, 2]:
        t = math.sqrt(1.0 - R[0, 0] + R[1, 1] - R[2, 2])
        q[2] = 0.5 * t
        t = 0.5 / t
        q[0] = (R[0, 2] - R[2, 0]) * t
        q[1] = (R[1, 0] + R[0, 1]) * t
        q[3] = (R[2, 1] + R[1, 2]) * t
    else:
        t = math.sqrt(1.0 - R[0, 0] - R[1, 1] + R[2, 2])
        q[3] = 0.5 * t
        t = 0.5 / t
        q[0] = (R[1, 0] - R[0, 1]) * t
        q[1] = (R[0, 2] + R[2, 0]) * t
        q[2] = (R[2, 1] + R[1, 2]) * t


@njit(cache=True)
def quat_from_two_vectors(src: np.ndarray, dst: np.ndarray, q: np.ndarray) -> None:
    """Shortest rotation taking src to dst (PX4 `Quaternion(src, dst)`, eps = 1e-5)."""
    cr = np.empty(3)
    cross3(src, dst, cr)
    dt = dot3(src, dst)
    if norm3(cr) < 1e-5 and dt < 0.0:
        a0, a1, a2 = abs(src[0]), abs(src[1]), abs(src[2])
        if a0 < a1:
            if a0 < a2:
                cr[0], cr[1], cr[2] = 0.0, src[2], -src[1]
            else:
                cr[0], cr[1], cr[2] = src[1], -src[0], 0.0
        elif a1 < a2:
            cr[0], cr[1], cr[2] = -src[2], 0.0, src[0]
        else:
            cr[0], cr[1], cr[2] = src[1], -src[0], 0.0
        n = norm3(cr)
        q[0] = 0.0
        q[1], q[2], q[3] = cr[0] / n, cr[1] / n, cr[2] / n
    else:
        q[0] = dt + math.sqrt(dot3(src, src) * dot3(dst, dst))
        q[1], q[2], q[3] = cr[0], cr[1], cr[2]
    quat_normalize(q)


@njit(cache=True)
def quat_yaw(q: np.ndarray) -> float:
    """Yaw of the ZYX Euler angles of q (PX4 `Eulerf(q).psi()`)."""
    return math.atan2(2.0 * (q[0] * q[3] + q[1] * q[2]), 1.0 - 2.0 * (q[2] * q[2] + q[3] * q[3]))


def euler_from_quat(q: np.ndarray) -> tuple[float, float, float]:
    """(roll, pitch, yaw) ZYX Euler angles of q, rad (PX4 `Eulerf`), for logging and tests."""
    w, x, y, z = (float(v) for v in q)
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw
