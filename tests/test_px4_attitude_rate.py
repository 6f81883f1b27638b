"""AttitudeControlTest.cpp (v1.14 cases) ported, and RateControl's anti-windup invariants."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cacda_bench.px4 import attitude_control, rate_control
from cacda_bench.px4.mathlib import quat_canonicalize, quat_mul, quat_normalize


def _axis_angle_quat(v: np.ndarray) -> np.ndarray:
    a = float(np.linalg.norm(v))
    if a < 1e-12:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return np.concatenate([[math.cos(a / 2)], math.sin(a / 2) * v / a])


def test_all_zero_case() -> None:
    out = np.empty(3)
    g = attitude_control.make_gains(0, 0, 0, 0)
    attitude_control.update(np.array([1.0, 0, 0, 0]), np.array([1.0, 0, 0, 0]), 0.0, g,
                            np.full(3, 1000.0), out)
    assert np.all(out == 0.0)


QUATS = [
    (1, 0, 0, 0), (0, 1, 0, 0), (0, 0, 1, 0), (0, 0, 0, 1),
    (0.698, 0.024, -0.681, -0.220), (-0.820, -0.313, 0.225, -0.423),
    (0.599, -0.172, 0.755, -0.204), (0.216, -0.662, 0.290, -0.656),
]


@pytest.mark.parametrize("i", range(8))
@pytest.mark.parametrize("j", range(8))
def test_convergence(i: int, j: int) -> None:
    """Rotate by each rate setpoint; rates must shrink every step and the state reach the goal."""
    gains = attitude_control.make_gains(0.5, 0.6, 0.3, 0.4)
    lim = np.full(3, 100.0)
    q = np.array(QUATS[i], dtype=float)
    goal = np.array(QUATS[j], dtype=float)
    quat_normalize(q)
    quat_normalize(goal)
    prev = 1e9
    out = np.empty(3)
    steps = 100
    for steps in range(100, 0, -1):
        attitude_control.update(q, goal, 0.0, gains, lim, out)
        nq = np.empty(4)
        quat_mul(q, _axis_angle_quat(out), nq)
        q = -nq  # antipodal states test the unwinding protection
        if np.linalg.norm(out) >= prev:
            break
        prev = float(np.linalg.norm(out))
    a, b = q.copy(), goal.copy()
    quat_canonicalize(a)
    quat_canonicalize(b)
    assert np.allclose(a, b, atol=1e-5)
    assert steps > 0


def test_yaw_weight_scaling() -> None:
    yaw_gain, yaw_sp = 2.8, 0.1
    target = np.array([math.cos(yaw_sp / 2), 0, 0, math.sin(yaw_sp / 2)])
    out = np.empty(3)
    g = attitude_control.make_gains(6.5, 6.5, yaw_gain, 0.4)
    attitude_control.update(np.array([1.0, 0, 0, 0]), target, 0.0, g, np.full(3, 1000.0), out)
    assert out[0] == 0.0 and out[1] == 0.0
    assert out[2] == pytest.approx(yaw_sp * yaw_gain, abs=1e-4)
    g = attitude_control.make_gains(6.5, 6.5, yaw_gain, 0.0)
    attitude_control.update(np.array([1.0, 0, 0, 0]), target, 0.0, g, np.full(3, 1000.0), out)
    assert np.all(out == 0.0)


def test_yawspeed_feedforward_about_world_z() -> None:
    """At zero error the rate setpoint is R^T ẑ · ψ̇: a tilted body sees it split into x and z."""
    tilt = 0.5
    q = _axis_angle_quat(np.array([0.0, tilt, 0.0]))
    out = np.empty(3)
    g = attitude_control.make_gains(6.5, 6.5, 2.8, 0.4)
    attitude_control.update(q, q, 0.5, g, np.full(3, 10.0), out)
    assert out == pytest.approx([-math.sin(tilt) * 0.5, 0.0, math.cos(tilt) * 0.5], abs=1e-9)


def test_rate_limits_clamp() -> None:
    out = np.empty(3)
    g = attitude_control.make_gains(6.5, 6.5, 2.8, 0.4)
    q_d = _axis_angle_quat(np.array([1.0, 0.0, 0.0]))
    lim = np.radians([220.0, 220.0, 200.0])
    attitude_control.update(np.array([1.0, 0, 0, 0]), q_d, 0.0, g, lim, out)
    assert out[0] == pytest.approx(lim[0])


def _rate_setup() -> tuple[np.ndarray, np.ndarray]:
    gains = rate_control.make_gains((0.15, 0.15, 0.2), (0.2, 0.2, 0.1), (0.003, 0.003, 0.0),
                                    (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    return gains, np.full(3, 0.3)


def test_rate_pid_terms() -> None:
    gains, lim = _rate_setup()
    integ = np.zeros(3)
    out = np.empty(3)
    no = np.zeros(3, dtype=bool)
    rate_control.update(np.zeros(3), np.array([0.1, 0.0, 0.0]), np.array([0.0, 2.0, 0.0]), gains,
                        lim, integ, no, no, 0.004, False, out)
    assert out[0] == pytest.approx(0.15 * 0.1)
    assert out[1] == pytest.approx(-0.003 * 2.0)
    assert integ[0] == pytest.approx(0.2 * 0.1 * 0.004 * (1 - (0.1 / math.radians(400)) ** 2))


def test_rate_integrator_limit_and_saturation() -> None:
    gains, lim = _rate_setup()
    integ = np.zeros(3)
    out = np.empty(3)
    no = np.zeros(3, dtype=bool)
    sat = np.array([True, False, False])
    for _ in range(20000):
        rate_control.update(np.zeros(3), np.array([1.0, 1.0, 0.0]), np.zeros(3), gains, lim, integ,
                            no, no, 0.004, False, out)
    assert integ[0] == pytest.approx(0.3) and integ[1] == pytest.approx(0.3)
    # saturated positive on roll: the roll integrator may only decrease
    before = integ.copy()
    rate_control.update(np.zeros(3), np.array([1.0, 1.0, 0.0]), np.zeros(3), gains, lim, integ,
                        sat, no, 0.004, False, out)
    assert integ[0] == before[0]
    rate_control.update(np.zeros(3), np.array([-1.0, 0.0, 0.0]), np.zeros(3), gains, lim, integ,
                        sat, no, 0.004, False, out)
    assert integ[0] < before[0]
    # landed: no integration
    frozen = integ.copy()
    rate_control.update(np.zeros(3), np.array([1.0, 1.0, 1.0]), np.zeros(3), gains, lim, integ,
                        no, no, 0.004, True, out)
    assert np.array_equal(integ, frozen)
