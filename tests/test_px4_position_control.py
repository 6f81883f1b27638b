"""PX4's PositionControlTest.cpp, ported with its fixture and expected values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cacda_bench.px4 import position_control as pc

MAXIMUM_THRUST = 0.9
HORIZONTAL_THRUST_MARGIN = 0.3


def fixture_cfg(tilt: float = 1.0, hover: float = 0.5) -> np.ndarray:
    return pc.make_config((1, 1, 1), (20, 20, 20), (20, 20, 20), (20, 20, 20), 1.0, 1.0, 1.0,
                          0.1, MAXIMUM_THRUST, HORIZONTAL_THRUST_MARGIN, tilt, hover)


class Controller:
    """PositionControlBasicTest: fixture, NaN setpoint, zero state, update(0.1)."""

    def __init__(self) -> None:
        self.cfg = fixture_cfg()
        self.vel_int = np.zeros(3)
        self.state = np.zeros(pc.ST_SIZE)
        self.sp = np.full(pc.SP_SIZE, np.nan)
        self.out = np.zeros(pc.O_SIZE)

    def run(self) -> bool:
        return pc.update(self.sp, self.state, self.cfg, self.vel_int, self.out, 0.1)

    @property
    def thrust(self) -> np.ndarray:
        return self.out[pc.O_THR:pc.O_THR + 3]

    @property
    def body_z(self) -> np.ndarray:
        q = self.out[pc.O_QD:pc.O_QD + 4]
        from cacda_bench.px4.mathlib import quat_dcm_z

        z = np.empty(3)
        quat_dcm_z(q, z)
        return z

    def euler(self) -> tuple[float, float, float]:
        from cacda_bench.px4.mathlib import euler_from_quat

        return euler_from_quat(self.out[pc.O_QD:pc.O_QD + 4])


@pytest.fixture
def ctl() -> Controller:
    return Controller()


def _check_direction(c: Controller) -> None:
    assert c.thrust[0] > 0 and c.thrust[1] > 0 and c.thrust[2] < 0
    z = c.body_z
    assert z[0] < 0 and z[1] < 0 and z[2] > 0


def test_position_direction(ctl: Controller) -> None:
    ctl.sp[0:3] = (0.1, 0.1, -0.1)
    assert ctl.run()
    _check_direction(ctl)


def test_velocity_direction(ctl: Controller) -> None:
    ctl.sp[3:6] = (0.1, 0.1, -0.1)
    assert ctl.run()
    _check_direction(ctl)


def test_tilt_limit(ctl: Controller) -> None:
    ctl.sp[0:3] = (10.0, 10.0, 0.0)
    assert ctl.run()
    angle = math.acos(ctl.body_z[2])
    assert 0.0 < angle <= 1.0
    ctl.cfg[pc.C_TILT] = 0.5
    assert ctl.run()
    angle = math.acos(ctl.body_z[2])
    assert 0.0 < angle <= 0.50001


def test_velocity_limit(ctl: Controller) -> None:
    ctl.sp[0:3] = (10.0, 10.0, -10.0)
    assert ctl.run()
    assert math.hypot(ctl.out[0], ctl.out[1]) <= 1.0 + 1e-12
    assert abs(ctl.out[2]) <= 1.0


def test_max_thrust_limit(ctl: Controller) -> None:
    ctl.sp[0:3] = (10.0, 10.0, -10.0)
    ctl.run()
    t = ctl.thrust
    assert np.linalg.norm(t) == pytest.approx(MAXIMUM_THRUST, rel=1e-6)
    assert t[0] == pytest.approx(HORIZONTAL_THRUST_MARGIN / math.sqrt(2), rel=1e-6)
    assert t[1] == pytest.approx(HORIZONTAL_THRUST_MARGIN / math.sqrt(2), rel=1e-6)
    assert t[2] == pytest.approx(-math.sqrt(MAXIMUM_THRUST**2 - HORIZONTAL_THRUST_MARGIN**2), rel=1e-6)
    assert ctl.out[pc.O_THRUST_BODY_Z] == pytest.approx(-MAXIMUM_THRUST, rel=1e-6)
    roll, _, _ = ctl.euler()
    assert roll == pytest.approx(math.asin((HORIZONTAL_THRUST_MARGIN / math.sqrt(2)) / MAXIMUM_THRUST),
                                 rel=1e-5)


def test_min_thrust_limit(ctl: Controller) -> None:
    ctl.sp[0:3] = (10.0, 0.0, 10.0)
    ctl.run()
    assert np.linalg.norm(ctl.thrust) == pytest.approx(0.1, rel=1e-6)
    assert ctl.out[pc.O_THRUST_BODY_Z] == pytest.approx(-0.1, rel=1e-6)
    roll, pitch, _ = ctl.euler()
    assert roll == pytest.approx(0.0, abs=1e-6)
    assert pitch == pytest.approx(-1.0, rel=1e-5)


def test_failsafe_input(ctl: Controller) -> None:
    ctl.sp[5] = 0.1
    ctl.sp[6:8] = 0.0
    assert ctl.run()
    tz = ctl.out[pc.O_THRUST_BODY_Z]
    assert -0.5 < ctl.thrust[2] < -0.1
    assert -0.5 < tz <= -0.1


def test_idle_thrust(ctl: Controller) -> None:
    ctl.sp[6:9] = (0.0, 0.0, 100.0)
    assert ctl.run()
    assert ctl.thrust[0] == 0.0 and ctl.thrust[1] == 0.0
    assert ctl.thrust[2] == pytest.approx(-0.1, rel=1e-6)


def test_input_combinations_position(ctl: Controller) -> None:
    ctl.sp[0:3] = (0.1, 0.2, 0.3)
    assert ctl.run()
    assert np.all(np.isfinite(ctl.out[0:9]))


def test_input_combinations_position_velocity(ctl: Controller) -> None:
    ctl.sp[3], ctl.sp[4], ctl.sp[2] = 0.1, 0.2, 0.3
    assert ctl.run()
    assert ctl.out[0] == pytest.approx(0.1) and ctl.out[1] == pytest.approx(0.2)
    assert np.all(np.isfinite(ctl.out[0:9]))


def test_setpoint_validity_simple(ctl: Controller) -> None:
    assert not ctl.run()
    ctl.sp[0] = 0.1
    assert not ctl.run()
    ctl.sp[1] = 0.2
    assert not ctl.run()
    ctl.sp[8] = 0.3
    assert ctl.run()


def test_setpoint_validity_all_combinations() -> None:
    slots = [0, 3, 6, 1, 4, 7, 2, 5, 8]  # x, vx, ax, y, vy, ay, z, vz, az
    for combination in range(512):
        c = Controller()
        for j in range(9):
            if combination & (1 << j):
                c.sp[slots[j]] = combination / (j + 1)
        has_x = (combination & 7) != 0
        has_y = ((combination >> 3) & 7) != 0
        has_z = ((combination >> 6) & 7) != 0
        pairs = (combination & 7) == ((combination >> 3) & 7)
        assert c.run() == (has_x and has_y and has_z and pairs), combination


def test_invalid_state(ctl: Controller) -> None:
    ctl.sp[0:3] = (0.1, 0.2, 0.3)
    ctl.state[0] = np.nan
    assert not ctl.run()
    ctl.state[3] = np.nan
    assert not ctl.run()
    ctl.state[0] = 0.0
    assert not ctl.run()
    ctl.state[3] = 0.0
    ctl.state[7] = np.nan
    assert not ctl.run()


def test_update_hover_thrust(ctl: Controller) -> None:
    ctl.cfg[pc.C_HOVER] = 0.6
    ctl.sp[3:6] = (0.0, 0.0, -0.0)
    assert ctl.run()
    assert ctl.thrust[2] == pytest.approx(-0.6, abs=1e-12)
    pc.update_hover_thrust(ctl.vel_int, ctl.out[pc.O_ACC + 2], 0.6, 0.7)
    ctl.cfg[pc.C_HOVER] = 0.7
    assert ctl.run()
    assert ctl.thrust[2] == pytest.approx(-0.6, abs=1e-6)


def test_constrain_xy_gives_position_priority() -> None:
    # ControlMathTest's constrainXY cases: the sum fits / v0 alone exceeds / general case
    assert pc.constrain_xy(0.5, 0.0, 0.2, 0.0, 1.0) == pytest.approx((0.7, 0.0))
    assert pc.constrain_xy(2.0, 0.0, 0.0, 1.0, 1.0) == pytest.approx((1.0, 0.0))
    vx, vy = pc.constrain_xy(0.5, 0.0, 0.0, 2.0, 1.0)
    assert math.hypot(vx, vy) == pytest.approx(1.0)
    assert vx == pytest.approx(0.5)
