"""The one place where the simulator's frames meet PX4's.

MuJoCo world: ENU-like (x east, y north, z up); vehicle body: FLU (x forward, y left, z up).
PX4 and MAVLink: NED world (x north, y east, z down); FRD body (x forward, y right, z down).
Quaternions are (w, x, y, z) and rotate body vectors into world vectors.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cacda_bench.px4.mathlib import quat_mul

_S = math.sqrt(0.5)
Q_NED_FROM_ENU = np.array([0.0, _S, _S, 0.0])  # π about (1, 1, 0)/√2: (e, n, u) -> (n, e, -d)
Q_FLU_FROM_FRD = np.array([0.0, 1.0, 0.0, 0.0])  # π about x


@njit(cache=True)
def vec_enu_to_ned(v: np.ndarray, out: np.ndarray) -> None:
    """World vector ENU -> NED (the map is its own inverse)."""
    x, y, z = v[0], v[1], v[2]
    out[0] = y
    out[1] = x
    out[2] = -z


@njit(cache=True)
def vec_flu_to_frd(v: np.ndarray, out: np.ndarray) -> None:
    """Body vector FLU -> FRD (the map is its own inverse)."""
    x, y, z = v[0], v[1], v[2]
    out[0] = x
    out[1] = -y
    out[2] = -z


@njit(cache=True)
def quat_enu_flu_to_ned_frd(q: np.ndarray, out: np.ndarray) -> None:
    """Attitude of FLU body in ENU world -> attitude of FRD body in NED world."""
    tmp = np.empty(4)
    quat_mul(q, Q_FLU_FROM_FRD, tmp)
    quat_mul(Q_NED_FROM_ENU, tmp, out)


@njit(cache=True)
def quat_ned_frd_to_enu_flu(q: np.ndarray, out: np.ndarray) -> None:
    """Inverse of `quat_enu_flu_to_ned_frd` (both fixed rotations are their own inverses)."""
    tmp = np.empty(4)
    quat_mul(q, Q_FLU_FROM_FRD, tmp)
    quat_mul(Q_NED_FROM_ENU, tmp, out)


def yaw_enu_to_ned(yaw_enu: float) -> float:
    """Heading: ENU yaw (from east, counter-clockwise) -> NED yaw (from north, clockwise)."""
    return math.atan2(math.cos(yaw_enu), math.sin(yaw_enu))


def yaw_ned_to_enu(yaw_ned: float) -> float:
    """Heading: NED yaw -> ENU yaw (the map is its own inverse)."""
    return math.atan2(math.cos(yaw_ned), math.sin(yaw_ned))
