"""The SITL endpoints, driven by pymavlink from this (separate) process over loopback."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator

import pytest
from pymavlink import mavutil

from cacda_bench.offboard.mavros import body_velocity_setpoint

SPEED = 4.0
OFFBOARD = 6 << 16
LOITER = (4 << 16) | (3 << 24)


def _free_offset() -> int:
    import random

    for off in random.Random(os.getpid()).sample(range(300, 3000, 10), 200):
        ok = True
        for port in [b + off + k for b in (14580, 18570, 14540) for k in range(6)]:
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                ok = False
            finally:
                s.close()
        if ok:
            return off
    raise RuntimeError("no free ports")


@pytest.fixture
def sitl(request: pytest.FixtureRequest) -> Iterator[tuple[int, subprocess.Popen]]:
    scene = getattr(request, "param", "hover")
    off = _free_offset()
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "cacda_bench.sitl",
            scene,
            "--speed",
            str(SPEED),
            "--port-offset",
            str(off),
            "--duration",
            "120",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        env=env,
    )
    assert p.stdout is not None
    line = p.stdout.readline()
    assert "PX4 SITL ports" in line, line
    yield off, p
    if p.poll() is None:
        p.terminate()
        p.communicate(timeout=10)


class Client:
    """A pymavlink client that keeps draining its socket, so what it reads is current."""

    def __init__(self, port: int):
        self.m = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255)
        hb = self.m.wait_heartbeat(timeout=15)
        assert hb is not None
        self.hb = hb
        self.tgt = self.m.target_system
        self.last: dict[str, object] = {}

    def pump(self, seconds: float, setpoint: tuple[float, float, float] | None = None) -> None:
        end = time.monotonic() + seconds
        next_sp = 0.0
        while time.monotonic() < end:
            if setpoint is not None and time.monotonic() >= next_sp:
                self.m.mav.send(
                    body_velocity_setpoint(setpoint[0], 0.0, setpoint[1], setpoint[2], target_system=self.tgt)
                )
                next_sp = time.monotonic() + 0.05 / SPEED  # 20 Hz of sim time
            msg = self.m.recv_match(blocking=True, timeout=0.01)
            if msg is not None:
                self.last[msg.get_type()] = msg
                self.drain()

    def drain(self) -> None:
        """Read everything the socket holds now."""
        msg = self.m.recv_match(blocking=False)
        while msg is not None:
            self.last[msg.get_type()] = msg
            msg = self.m.recv_match(blocking=False)

    def command(self, cmd: int, *params: float) -> int:
        """COMMAND_LONG until its COMMAND_ACK, resent each second as MAVSDK resends (confirmation counting
        the resends) for up to 10 s of wall time: a client whose socket buffer filled while it read nothing
        loses datagrams, the ACK among them, as with PX4."""
        p = list(params) + [0.0] * (7 - len(params))
        self.last.pop("COMMAND_ACK", None)
        for attempt in range(10):
            self.drain()
            self.m.mav.command_long_send(self.tgt, 1, cmd, attempt, *p)
            for _ in range(50):
                self.pump(0.02)
                ack = self.last.get("COMMAND_ACK")
                if ack is not None and ack.command == cmd:  # type: ignore[attr-defined]
                    return int(ack.result)  # type: ignore[attr-defined]
        raise AssertionError(f"no COMMAND_ACK for {cmd}")


def test_offboard_flight_and_failsafe(sitl: tuple[int, subprocess.Popen]) -> None:
    off, _ = sitl
    c = Client(14540 + off)
    assert c.hb.autopilot == 12 and c.hb.type == 2 and c.hb.custom_mode == LOITER
    c.pump(0.3)
    assert c.last["SYS_STATUS"].onboard_control_sensors_health & (1 << 28)  # armable
    assert c.last["EXTENDED_SYS_STATE"].landed_state == 1
    assert c.command(400, 1.0) == 0  # arm
    c.pump(0.3, (0.0, 1.0, 0.0))  # proof of life before OFFBOARD
    assert c.command(176, 1.0, 6.0) == 0
    c.pump(8.0 / SPEED * 1.5, (0.0, 1.0, 0.0))  # spool-up 1 s, ramp 3 s, climb
    lp = c.last["LOCAL_POSITION_NED"]
    assert lp.z < -1.0  # type: ignore[attr-defined]
    x0 = lp.x  # type: ignore[attr-defined]
    c.pump(4.0 / SPEED, (1.0, 0.0, 0.0))  # forward, facing east (NED y)
    lp = c.last["LOCAL_POSITION_NED"]
    assert lp.vy > 0.5 and abs(lp.x - x0) < 0.5  # type: ignore[attr-defined]
    assert c.last["HEARTBEAT"].custom_mode == OFFBOARD
    c.pump(2.5 / SPEED)  # stop streaming: COM_OF_LOSS_T = 1 s of sim time
    assert c.last["HEARTBEAT"].custom_mode == LOITER
    assert c.command(12345) == 3  # unknown command: UNSUPPORTED
    assert c.command(512, 148.0) == 0 and "AUTOPILOT_VERSION" in c.last
    assert c.command(21) == 0  # land
    c.pump(6.0 / SPEED)
    assert c.last["EXTENDED_SYS_STATE"].landed_state in (1, 4)


def test_garbage_and_wrong_targets_are_counted_not_fatal(sitl: tuple[int, subprocess.Popen]) -> None:
    off, proc = sitl
    c = Client(14540 + off)
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    for junk in (b"\xfd\x09\x00", os.urandom(300), b"\xfe" * 40, b""):
        s.sendto(junk, ("127.0.0.1", 14580 + off))
    c.m.mav.command_long_send(77, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)  # other system
    c.pump(0.5)
    assert c.command(400, 1.0) == 0  # still answering
    proc.terminate()
    out, _ = proc.communicate(timeout=10)
    assert "garbage" in out and "wrong_target" in out


def test_mavros_set_mode_and_requests(sitl: tuple[int, subprocess.Popen]) -> None:
    """MAVROS switches modes with SET_MODE (#11); PX4 answers with an ACK for command 176."""
    off, _ = sitl
    c = Client(14540 + off)
    assert c.command(400, 1.0) == 0
    c.pump(0.3, (0.0, 1.0, 0.0))
    c.last.pop("COMMAND_ACK", None)
    c.m.mav.set_mode_send(c.tgt, 1 | 128, OFFBOARD)
    c.pump(0.3, (0.0, 1.0, 0.0))
    assert c.last["COMMAND_ACK"].command == 176 and c.last["COMMAND_ACK"].result == 0
    c.pump(0.3, (0.0, 1.0, 0.0))
    assert c.last["HEARTBEAT"].custom_mode == OFFBOARD
    assert c.last["HEARTBEAT"].base_mode & 128  # armed
    assert c.command(512, 242.0) == 0 and "HOME_POSITION" in c.last
    assert c.command(400, 7.0) == 2  # out of range: DENIED, counted


@pytest.mark.parametrize("sitl", ["hover6"], indirect=True)
def test_several_vehicles_at_once_each_in_its_own_local_frame(sitl: tuple[int, subprocess.Popen]) -> None:
    """As PX4 SITL instances: each vehicle's local frame starts where it stands (hover6's starts lie 6 m
    apart on a circle), its global position is the world's; a LOCAL_NED position setpoint of (0, 0, -2)
    climbs over its own start, not over the world's centre."""
    off, _ = sitl
    a, b = Client(14540 + off), Client(14541 + off)
    assert (a.tgt, b.tgt) == (1, 2)
    a.pump(0.3)
    b.pump(0.3)
    for c in (a, b):
        lp = c.last["LOCAL_POSITION_NED"]
        assert abs(lp.x) < 0.05 and abs(lp.y) < 0.05 and abs(lp.z) < 0.05  # type: ignore[attr-defined]
        home = c.last.get("HOME_POSITION")
        assert home is None or abs(home.x) < 0.05  # type: ignore[attr-defined]
    ga, gb = a.last["GLOBAL_POSITION_INT"], b.last["GLOBAL_POSITION_INT"]
    assert abs(ga.lat - gb.lat) > 100 or abs(ga.lon - gb.lon) > 100  # type: ignore[attr-defined]
    up = mavutil.mavlink.MAVLink_set_position_target_local_ned_message(
        0, b.tgt, 1, mavutil.mavlink.MAV_FRAME_LOCAL_NED, 0b0000_1111_1111_1000, 0.0, 0.0, -2.0,
        0, 0, 0, 0, 0, 0, 0, 0)
    b.m.mav.send(up)
    assert b.command(176, 1.0, 6.0) == 0 and b.command(400, 1.0) == 0  # OFFBOARD, then arm
    t0 = b.last["LOCAL_POSITION_NED"].time_boot_ms  # type: ignore[attr-defined]
    end = time.monotonic() + 120.0  # sim time, not wall time: a loaded machine runs the SITL slower
    while time.monotonic() < end and b.last["LOCAL_POSITION_NED"].time_boot_ms - t0 < 9000:  # type: ignore[attr-defined]
        b.m.mav.send(up)
        b.pump(0.05 / SPEED)
    lp = b.last["LOCAL_POSITION_NED"]
    assert lp.z < -1.0  # type: ignore[attr-defined]
    assert abs(lp.x) < 0.3 and abs(lp.y) < 0.3  # type: ignore[attr-defined]
    assert a.command(400, 1.0) == 0


@pytest.mark.parametrize(("args", "message"), [
    (["hover", "--port-offset", "46966"],
     "--port-offset 46966: 1 vehicle(s) would use UDP ports 61506 to 65536"),
    (["hover6", "--port-offset", "46961"],
     "6 vehicle(s) would use UDP ports 61501 to 65536, outside 1-65535"),
    (["hover", "--port-offset", "-14540"], "UDP ports 0 to 4030, outside 1-65535 (the offset must lie in "
                                           "-14539..46965)"),
    (["hover", "--duration", "-1"], "--duration -1.0 must be >= 0 s"),
    (["hover", "--speed", "0"], "--speed 0.0 must be > 0"),
])
def test_bad_flags_are_refused_by_name(args: list[str], message: str,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    from cacda_bench.sitl import main

    assert main(args) == 2
    assert message in capsys.readouterr().err


def test_the_largest_port_offsets_are_served() -> None:
    from cacda_bench.mavlink.transport import check_port_offset

    check_port_offset(46965, 1)  # GCS 18570 + 46965 = 65535
    check_port_offset(46960, 6)
    check_port_offset(-14539, 6)  # the GCS remote 14550 and the offboard remote 14540 + offset >= 1


def test_port_in_use_is_a_clear_error() -> None:
    off = _free_offset()
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 14580 + off))
    try:
        r = subprocess.run(
            [sys.executable, "-m", "cacda_bench.sitl", "hover", "--port-offset", str(off), "--duration", "1"],
            capture_output=True,
            text=True,
            timeout=60,
        )
    finally:
        s.close()
    assert r.returncode == 2 and f"UDP port {14580 + off} is already in use" in r.stderr


def test_parameters_list_read_and_set(sitl: tuple[int, subprocess.Popen]) -> None:
    """What QGroundControl does first: list the parameters, then read and set one."""
    import struct

    off, _ = sitl
    c = Client(14540 + off)
    c.m.mav.param_request_list_send(c.tgt, 1)
    values: dict[str, object] = {}
    end = time.monotonic() + 5.0
    while time.monotonic() < end:
        msg = c.m.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.2)
        if msg is not None:
            values[msg.param_id] = msg
            if len(values) == msg.param_count:
                break
    assert "MC_ROLL_P" in values and len(values) == values["MC_ROLL_P"].param_count  # type: ignore[attr-defined]
    assert values["MC_ROLL_P"].param_value == pytest.approx(6.5)  # type: ignore[attr-defined]
    com = values["COM_OBL_RC_ACT"]
    assert com.param_type == 6 and struct.unpack("<i", struct.pack("<f", com.param_value))[0] == 0  # type: ignore[attr-defined]
    c.m.mav.param_set_send(c.tgt, 1, b"MPC_XY_VEL_MAX", 5.0, 9)
    end = time.monotonic() + 3.0
    while time.monotonic() < end:
        msg = c.m.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.2)
        if msg is not None and msg.param_id == "MPC_XY_VEL_MAX":
            assert msg.param_value == pytest.approx(5.0)
            return
    raise AssertionError("no PARAM_VALUE echo for PARAM_SET")


@pytest.mark.parametrize("order", ["command_long", "set_mode"])
def test_offboard_before_arming_flies_in_offboard(sitl: tuple[int, subprocess.Popen], order: str) -> None:
    """MAVROS's offboard example: stream setpoints, switch to OFFBOARD, then arm."""
    off, _ = sitl
    c = Client(14540 + off)
    c.pump(0.3, (0.0, 1.0, 0.0))
    if order == "command_long":
        assert c.command(176, 1.0, 6.0) == 0
    else:
        c.last.pop("COMMAND_ACK", None)
        c.m.mav.set_mode_send(c.tgt, 1, OFFBOARD)
        c.pump(0.3, (0.0, 1.0, 0.0))
        assert c.last["COMMAND_ACK"].result == 0  # type: ignore[attr-defined]
    assert c.command(400, 1.0) == 0
    c.pump(8.0 / SPEED * 1.5, (0.0, 1.0, 0.0))  # spool-up, ramp, climb: still streaming
    assert c.last["HEARTBEAT"].custom_mode == OFFBOARD and c.last["HEARTBEAT"].base_mode & 128
    assert c.last["LOCAL_POSITION_NED"].z < -1.0  # type: ignore[attr-defined]


def test_non_finite_command_parameters_are_denied_and_counted(sitl: tuple[int, subprocess.Popen]) -> None:
    off, proc = sitl
    c = Client(14540 + off)
    nan, inf = float("nan"), float("inf")
    for cmd, params in ((176, (nan, 6.0)), (176, (1.0, inf)), (511, (nan, 1e5)), (512, (nan,)),
                        (512, (-inf,)), (400, (nan,))):
        assert c.command(cmd, *params) == 2, (cmd, params)
    assert c.command(400, 1.0) == 0  # still answering
    proc.terminate()
    out, _ = proc.communicate(timeout=10)
    assert "non_finite" in out


def test_a_parameter_set_in_flight_reaches_the_commander(sitl: tuple[int, subprocess.Popen]) -> None:
    off, _ = sitl
    c = Client(14540 + off)
    c.m.mav.param_set_send(c.tgt, 1, b"COM_DISARM_PRFLT", 3.0, 9)
    c.pump(0.2)
    assert c.command(400, 1.0) == 0
    c.pump(2.0 / SPEED)  # 2 s of sim time: still armed
    assert c.last["HEARTBEAT"].base_mode & 128
    c.pump(2.5 / SPEED)  # past 3 s with no takeoff (the default would wait 10 s)
    assert not c.last["HEARTBEAT"].base_mode & 128


def test_a_setpoint_that_uses_nothing_keeps_no_offboard_link(sitl: tuple[int, subprocess.Popen]) -> None:
    off, _ = sitl
    c = Client(14540 + off)
    end = time.monotonic() + 0.5
    while time.monotonic() < end:  # type_mask 4095: every field ignored
        c.m.mav.set_position_target_local_ned_send(0, c.tgt, 1, 1, 4095, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0)
        c.pump(0.02)
    assert c.command(176, 1.0, 6.0) == 1  # no offboard signal: OFFBOARD refused


def test_message_intervals_are_per_link(sitl: tuple[int, subprocess.Popen]) -> None:
    """SET_MESSAGE_INTERVAL changes the rate of the link it came on only (PX4 keeps rates per link)."""
    off, _ = sitl
    gcs = mavutil.mavlink_connection("udpin:127.0.0.1:14550", source_system=254)
    c = Client(14540 + off)
    assert c.command(511, 30.0, -1.0) == 0  # ATTITUDE off on the offboard link
    c.pump(0.3)
    c.last.pop("ATTITUDE", None)
    c.pump(1.0)
    assert "ATTITUDE" not in c.last
    seen = 0
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        msg = gcs.recv_match(type="ATTITUDE", blocking=True, timeout=0.1)
        if msg is not None and msg.get_srcSystem() == c.tgt:
            seen += 1
    gcs.close()
    assert seen > 5  # the GCS link keeps its stream
