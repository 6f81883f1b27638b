"""The endpoint under hostile input, in process over loopback UDP: random bytes, truncated frames, bad
CRCs, and NaN / +inf / -inf in every float field of every message it handles (COMMAND_LONG for every
command it knows). Nothing is fatal, the vehicle's state stays finite, every bad datagram is counted,
and the whole run is bounded (a fixed count of datagrams, a fixed seed)."""

from __future__ import annotations

import math
import random
import socket

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as mav

from cacda_bench.mavlink.endpoint import HANDLED, OFFBOARD_BASE, VehicleEndpoint
from cacda_bench.px4.commander import Commander
from cacda_bench.sim.world import Sim
from tests.test_sitl import _free_offset

COMMANDS = (176, 400, 511, 512, 520, 22, 21, 12345)
BAD = (math.nan, math.inf, -math.inf)


def _valid(kind: str) -> list[mav.MAVLink_message]:
    """Well-formed instances of a handled message (COMMAND_LONG: one per command)."""
    if kind == "HEARTBEAT":
        return [mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)]
    if kind == "SET_POSITION_TARGET_LOCAL_NED":
        return [mav.MAVLink_set_position_target_local_ned_message(
            0, 1, 1, f, 0, 1.0, 2.0, -2.0, 0.5, 0.5, -0.5, 0.1, 0.1, 0.1, 0.3, 0.2)
            for f in (mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_BODY_NED)]
    if kind == "COMMAND_LONG":
        return [mav.MAVLink_command_long_message(1, 1, c, 0, 1.0, 6.0, 0.0, 0.0, 0.0, 0.0, 0.0)
                for c in COMMANDS]
    if kind == "PARAM_REQUEST_LIST":
        return [mav.MAVLink_param_request_list_message(1, 1)]
    if kind == "PARAM_REQUEST_READ":
        return [mav.MAVLink_param_request_read_message(1, 1, b"MPC_XY_VEL_MAX", -1)]
    if kind == "PARAM_SET":
        return [mav.MAVLink_param_set_message(1, 1, name, 1.0, 9)
                for name in (b"MPC_XY_VEL_MAX", b"COM_DISARM_PRFLT")]
    if kind == "SET_MODE":
        return [mav.MAVLink_set_mode_message(1, 1, 6 << 16)]
    raise AssertionError(f"no fuzz case for handled message {kind}")


def _float_fields(m: mav.MAVLink_message) -> list[str]:
    return [n for n, t in zip(m.fieldnames, m.fieldtypes, strict=True) if t in ("float", "double")]


@pytest.fixture
def endpoint():
    sim = Sim("hover", on_ground=True)
    cmd = Commander(sim)
    off = _free_offset()
    ep = VehicleEndpoint(sim, cmd, 0, off)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    yield sim, cmd, ep, tx, ("127.0.0.1", OFFBOARD_BASE + off)
    tx.close()
    ep.close()


def _deliver(sim: Sim, cmd: Commander, ep: VehicleEndpoint, tx: socket.socket, to: tuple[str, int],
             data: bytes) -> None:
    tx.sendto(data, to)
    for _ in range(50):  # loopback delivery is immediate, but not synchronous
        before = sum(ep.stats.values())
        ep.poll()
        if sum(ep.stats.values()) != before:
            break
    cmd.tick(0.02)
    sim.advance(5)
    ep.stream()
    assert np.isfinite(sim.positions()).all() and np.isfinite(sim.velocities()).all()


def test_every_handled_message_has_a_fuzz_case() -> None:
    for kind in HANDLED:
        assert _valid(kind)


def test_non_finite_fields_of_every_handled_message_are_never_fatal(endpoint) -> None:
    sim, cmd, ep, tx, to = endpoint
    packer = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    sent = 0
    for kind in sorted(HANDLED):
        for m in _valid(kind):
            for name in _float_fields(m):
                for bad in BAD:
                    setattr(m, name, bad)
                    _deliver(sim, cmd, ep, tx, to, m.pack(packer, force_mavlink1=False))
                    sent += 1
                    setattr(m, name, 1.0)
    assert sent > 100
    # each reached the endpoint; the bad ones are refused and counted, not acted on silently
    assert sum(v for k, v in ep.stats.items() if k.startswith("rx_")) == sent
    assert ep.stats["non_finite"] > 0 and ep.stats["setpoint_rejected"] > 0 and ep.stats["out_of_range"] > 0
    assert all(math.isfinite(float(v)) for v in sim.params.values())  # no parameter took a NaN or inf


def test_random_bytes_truncated_frames_and_bad_crcs_are_counted_as_garbage(endpoint) -> None:
    sim, cmd, ep, tx, to = endpoint
    rng = random.Random(0)
    packer = mav.MAVLink(None, srcSystem=255, srcComponent=190)
    frames = [m.pack(packer) for kind in sorted(HANDLED) for m in _valid(kind)]
    n = 0
    for _ in range(150):
        _deliver(sim, cmd, ep, tx, to, bytes(rng.randrange(256) for _ in range(rng.randrange(1, 280))))
        f = rng.choice(frames)
        _deliver(sim, cmd, ep, tx, to, f[:rng.randrange(1, len(f))])  # truncated
        bad = bytearray(f)
        bad[-1] ^= 0xFF  # CRC
        _deliver(sim, cmd, ep, tx, to, bytes(bad))
        n += 2
    assert ep.stats["garbage"] >= n  # every truncated frame and every bad CRC, at least
