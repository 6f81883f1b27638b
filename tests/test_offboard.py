"""PX4's SET_POSITION_TARGET_LOCAL_NED handling, MAVROS's sign flips, COM_OF_LOSS_T."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mavlink

from cacda_bench.offboard.mavros import body_velocity_setpoint
from cacda_bench.px4.offboard import VELOCITY_YAWRATE_MASK, OffboardReceiver
from cacda_bench.sim.world import Sim
from tests.conftest import fly


def _yaw_quat_ned(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def _msg(frame: int = 8, mask: int = VELOCITY_YAWRATE_MASK, target: int = 1, **kw: float):
    f = dict(x=0.0, y=0.0, z=0.0, vx=0.0, vy=0.0, vz=0.0, afx=0.0, afy=0.0, afz=0.0, yaw=0.0,
             yaw_rate=0.0)
    f.update(kw)
    return mavlink.MAVLink_set_position_target_local_ned_message(0, target, 1, frame, mask, **f)


def test_mavros_flips_flu_to_frd_and_enu_rate_to_ned() -> None:
    m = body_velocity_setpoint(1.0, 0.2, 0.3, 0.4, target_system=3)
    assert (m.coordinate_frame, m.type_mask) == (8, 1479)
    assert (m.vx, m.vy, m.vz, m.yaw_rate) == pytest.approx((1.0, -0.2, -0.3, -0.4))
    assert m.target_system == 3


@pytest.mark.parametrize("yaw", [0.0, 0.7, -2.5])
def test_body_frame_rotates_by_yaw_only(yaw: float) -> None:
    r = OffboardReceiver(system_id=1)
    tilted = np.array([math.cos(0.2), math.sin(0.2), 0.0, 0.0])  # roll 0.4 rad ...
    from cacda_bench.px4.mathlib import quat_mul

    q = np.empty(4)
    quat_mul(_yaw_quat_ned(yaw), tilted, q)  # ... under a heading of yaw
    assert r.handle(_msg(vx=1.0, vy=0.5, vz=0.3, yaw_rate=0.1), 1.0, q)
    c, s = math.cos(yaw), math.sin(yaw)
    assert r.setpoint[3:6] == pytest.approx([c * 1.0 - s * 0.5, s * 1.0 + c * 0.5, 0.3])
    assert np.all(np.isnan(r.setpoint[0:3])) and np.isnan(r.setpoint[9])
    assert r.setpoint[10] == pytest.approx(0.1)
    assert r.last_time == 1.0


def test_local_ned_frame_passes_through() -> None:
    r = OffboardReceiver(system_id=1)
    assert r.handle(_msg(frame=1, mask=0b110111111000, x=1, y=2, z=-3), 0.0, _yaw_quat_ned(1.0))
    assert r.setpoint[0:3] == pytest.approx([1, 2, -3])
    assert np.all(np.isnan(r.setpoint[3:11]))


@pytest.mark.parametrize("bit", [8, 16, 32])
def test_any_velocity_ignore_bit_drops_the_whole_velocity(bit: int) -> None:
    r = OffboardReceiver(system_id=1)
    with_position = (VELOCITY_YAWRATE_MASK & ~7) | bit
    assert r.handle(_msg(frame=1, mask=with_position, x=1.0, vx=1.0), 0.0, _yaw_quat_ned(0.0))
    assert np.all(np.isnan(r.setpoint[3:6])) and r.setpoint[0] == 1.0
    # with nothing else used, nothing is left: PX4 publishes no setpoint ("SET_POSITION_TARGET_LOCAL_NED
    # invalid") and the message keeps no offboard link alive
    assert not r.handle(_msg(mask=VELOCITY_YAWRATE_MASK | bit, vx=1.0), 1.0, _yaw_quat_ned(0.0))
    assert r.rejected["nothing_used"] == 1 and r.last_time == 0.0


@pytest.mark.parametrize(("kwargs", "reason"), [
    ({"frame": 9}, "frame_unsupported"),
    ({"frame": 12}, "frame_unsupported"),
    ({"target": 2}, "target_system"),
    ({"vx": math.nan}, "non_finite"),
    ({"yaw_rate": math.inf}, "non_finite"),
    ({"mask": 512 | 7}, "force_set_with_acceleration"),
])
def test_rejections_are_counted(kwargs: dict, reason: str) -> None:
    r = OffboardReceiver(system_id=1)
    assert not r.handle(_msg(**kwargs), 0.0, _yaw_quat_ned(0.0))
    assert r.rejected[reason] == 1 and r.accepted == 0
    assert np.all(np.isnan(r.setpoint))


def test_ignored_nan_fields_are_fine() -> None:
    r = OffboardReceiver(system_id=1)
    assert r.handle(_msg(x=math.nan, yaw=math.nan, vx=0.5), 0.0, _yaw_quat_ned(0.0))


def test_offboard_loss_failsafe_holds_within_com_of_loss_t() -> None:
    sim = Sim("hover")
    fly(sim, lambda t: (1.0, 0.0), 2.0)  # streaming: no failsafe
    assert sim.mode(0) == "OFFBOARD" and not sim.events
    last = sim.receivers[0].last_time
    sim.advance(round(2.0 / sim.timing.physics_dt))  # stop streaming
    loss = [e for e in sim.events if e.kind == "offboard_loss"]
    assert len(loss) == 1 and sim.mode(0) == "HOLD"
    loss_t = sim.params["COM_OF_LOSS_T"]
    assert last + loss_t < loss[0].time <= last + loss_t + sim.timing.physics_dt + 1e-9
    hold_at = sim.positions()[0].copy()
    sim.advance(round(4.0 / sim.timing.physics_dt))
    assert np.linalg.norm(sim.velocities()[0]) < 0.05  # braked and holding
    assert np.linalg.norm(sim.positions()[0] - hold_at) < 1.0
    # setpoints no longer move it until the client switches back to OFFBOARD
    sim.send(0, body_velocity_setpoint(1.0, 0, 0, 0, target_system=1))
    assert sim.mode(0) == "HOLD"
    assert sim.set_offboard(0) and sim.mode(0) == "OFFBOARD"
