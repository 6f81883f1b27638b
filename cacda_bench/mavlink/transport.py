"""The endpoint's UDP links: a socket bound as PX4 SITL binds it, its parser, the peer a client last sent
from, and the link's own stream rates; receiving (bounded per tick) and sending (to the link's remote and
its last peer)."""

from __future__ import annotations

import socket
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import common as mav

from cacda_bench.errors import UserInputError
from cacda_bench.px4.commander import Commander
from cacda_bench.sim.world import Sim

# PX4 SITL instance i's ports: onboard link bound at OFFBOARD_BASE + i, sending to OFFBOARD_REMOTE + i;
# GCS link bound at GCS_BASE + i, sending to GCS_REMOTE
OFFBOARD_BASE, OFFBOARD_REMOTE, GCS_BASE, GCS_REMOTE = 14580, 14540, 18570, 14550

# onboard-mode stream rates, Hz (mavlink_main.cpp)
STREAMS = {
    "HEARTBEAT": 1.0,
    "ATTITUDE": 100.0,
    "ATTITUDE_QUATERNION": 50.0,
    "GLOBAL_POSITION_INT": 50.0,
    "LOCAL_POSITION_NED": 30.0,
    "ALTITUDE": 10.0,
    "EXTENDED_SYS_STATE": 5.0,
    "SYS_STATUS": 5.0,
    "HOME_POSITION": 0.5,
}


def check_port_offset(offset: int, n: int) -> None:
    """`n` vehicles' ports shifted by `offset` (sitl's --port-offset) must all be UDP ports."""
    lo = min(OFFBOARD_BASE, OFFBOARD_REMOTE, GCS_BASE, GCS_REMOTE) + offset
    hi = max(OFFBOARD_BASE + n - 1, OFFBOARD_REMOTE + n - 1, GCS_BASE + n - 1, GCS_REMOTE) + offset
    if lo < 1 or hi > 65535:
        raise UserInputError(
            f"--port-offset {offset}: {n} vehicle(s) would use UDP ports {lo} to {hi}, outside 1-65535 "
            f"(the offset must lie in {1 - min(OFFBOARD_REMOTE, GCS_REMOTE)}.."
            f"{65535 - (GCS_BASE + n - 1)})")


def bind_udp(port: int) -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.bind(("127.0.0.1", port))
    except OSError as exc:
        s.close()
        raise UserInputError(
            f"UDP port {port} is already in use ({exc.strerror}); another SITL instance? choose --port-offset"
        ) from None
    s.setblocking(False)
    return s


@dataclass
class Link:
    name: str
    sock: socket.socket
    remote: tuple[str, int]
    parser: Any = None
    peer: tuple[str, int] | None = None
    # the link's stream rates, Hz, and when each is next due (PX4 keeps them per MAVLink instance:
    # SET_MESSAGE_INTERVAL changes the link it came on)
    rates: dict[str, float] = field(default_factory=lambda: dict(STREAMS))
    next_due: dict[str, float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.parser = mav.MAVLink(None)
        self.parser.robust_parsing = True



class EndpointState:
    """What the endpoint's parts share (VehicleEndpoint sets it): the vehicle, its links and counters."""

    sim: Sim
    commander: Commander
    index: int
    sysid: int
    out: Any  # the MAVLink encoder of this vehicle's system and component ids
    links: list[Link]
    stats: Counter[str]
    origin: np.ndarray  # the vehicle's local frame's origin, world NED

    def handle(self, msg: Any, link: Link) -> None:
        raise NotImplementedError

    def poll(self) -> None:
        for link in self.links:
            for _ in range(256):  # bounded per tick: a flood cannot stall the simulation
                try:
                    data, addr = link.sock.recvfrom(65535)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:
                    self.stats["socket_errors"] += 1
                    break
                link.peer = addr
                # a datagram carries whole frames: a truncated one must not swallow the next
                link.parser = mav.MAVLink(None)
                link.parser.robust_parsing = True
                try:
                    msgs = link.parser.parse_buffer(data) or []
                except Exception:  # pymavlink raises on some malformed frames
                    self.stats["garbage"] += 1
                    continue
                for m in msgs:
                    if m.get_type() == "BAD_DATA":
                        self.stats["garbage"] += 1
                        continue
                    self.handle(m, link)
                if link.parser.buf_len() > 0:  # bytes left over: a truncated frame
                    self.stats["garbage"] += 1

    def _send(self, link: Link, msg: Any) -> None:
        try:
            buf = msg.pack(self.out)
            self.out.seq = (self.out.seq + 1) % 256
            link.sock.sendto(buf, link.remote)
            if link.peer is not None and link.peer != link.remote:
                link.sock.sendto(buf, link.peer)
        except OSError:
            self.stats["send_errors"] += 1

