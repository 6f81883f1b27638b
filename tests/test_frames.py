"""ENU/FLU <-> NED/FRD, checked against hand-computed vectors and both ways."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cacda_bench.px4.frames import (
    quat_enu_flu_to_ned_frd,
    quat_ned_frd_to_enu_flu,
    vec_enu_to_ned,
    yaw_enu_to_ned,
    yaw_ned_to_enu,
)
from cacda_bench.px4.mathlib import quat_to_dcm, quat_yaw


def test_vector_map() -> None:
    out = np.empty(3)
    vec_enu_to_ned(np.array([1.0, 2.0, 3.0]), out)
    assert out.tolist() == [2.0, 1.0, -3.0]


@pytest.mark.parametrize("yaw_enu", [0.0, 0.3, math.pi / 2, -2.0, 3.0])
def test_heading_nose_east_is_ned_yaw_90(yaw_enu: float) -> None:
    q = np.array([math.cos(yaw_enu / 2), 0, 0, math.sin(yaw_enu / 2)])
    qn = np.empty(4)
    quat_enu_flu_to_ned_frd(q, qn)
    assert math.remainder(quat_yaw(qn) - yaw_enu_to_ned(yaw_enu), 2 * math.pi) == pytest.approx(0, abs=1e-12)
    assert yaw_ned_to_enu(yaw_enu_to_ned(yaw_enu)) == pytest.approx(math.remainder(yaw_enu, 2 * math.pi))


@pytest.mark.parametrize("seed", range(10))
def test_attitude_round_trip_and_axes(seed: int) -> None:
    rng = np.random.default_rng(seed)
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    qn = np.empty(4)
    back = np.empty(4)
    quat_enu_flu_to_ned_frd(q, qn)
    quat_ned_frd_to_enu_flu(qn, back)
    assert np.allclose(back, q) or np.allclose(back, -q)
    # the FLU forward axis and the FRD forward axis are the same physical direction
    R, Rn = np.empty((3, 3)), np.empty((3, 3))
    quat_to_dcm(q, R)
    quat_to_dcm(qn, Rn)
    fwd_enu = R[:, 0]
    fwd_ned = np.empty(3)
    vec_enu_to_ned(fwd_enu, fwd_ned)
    assert Rn[:, 0] == pytest.approx(fwd_ned, abs=1e-12)
    # body z up (FLU) is body z down (FRD) negated
    up_ned = np.empty(3)
    vec_enu_to_ned(R[:, 2], up_ned)
    assert Rn[:, 2] == pytest.approx(-up_ned, abs=1e-12)
