"""One vehicle's MAVLink endpoint in PX4's dialect (../shared/reference/px4_cascade.md §8).

Links, as PX4 SITL instance i opens them (ROMFS px4-rc.mavlink): the onboard/API link binds UDP
14580 + i and sends to 14540 + i (MAVSDK, MAVROS, pymavlink `udpin:0.0.0.0:14540`); the GCS
link binds 18570 + i and sends to 14550 (QGroundControl). Replies also go to the address a
client last sent from. System id i + 1, component 1 (MAV_COMP_ID_AUTOPILOT1). Each vehicle has its
own local frame, as each PX4 SITL instance does: LOCAL_POSITION_NED, HOME_POSITION's x/y/z and
LOCAL_NED position setpoints are relative to where it started; global positions are the world's.

Bad input never stalls the loop: undecodable bytes, messages for other systems or components,
unknown messages and out-of-range fields are dropped and counted in `stats`.
"""

from __future__ import annotations

import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

from pymavlink.dialects.v20 import common as mav

from cacda_bench.mavlink.commands import Commands
from cacda_bench.mavlink.modes import nav_from_custom
from cacda_bench.mavlink.parameters import Parameters
from cacda_bench.mavlink.transport import GCS_BASE, GCS_REMOTE, OFFBOARD_BASE, OFFBOARD_REMOTE, Link, bind_udp
from cacda_bench.px4.commander import Commander
from cacda_bench.sim.world import Sim

__all__ = ["HANDLED", "OFFBOARD_BASE", "VehicleEndpoint"]

# messages the endpoint acts on (each counted as rx_<name>; any other is counted as "unhandled")
HANDLED = frozenset({"HEARTBEAT", "SET_POSITION_TARGET_LOCAL_NED", "COMMAND_LONG", "PARAM_REQUEST_LIST",
                     "PARAM_REQUEST_READ", "PARAM_SET", "SET_MODE"})


@dataclass
class VehicleEndpoint(Commands, Parameters):
    """One vehicle's endpoint: its two links (`transport`), the streams (`telemetry`), commands and modes
    (`commands`, `modes`), parameters (`parameters`); here, the links' set-up and the dispatch of what
    arrives."""

    sim: Sim
    commander: Commander
    index: int
    port_offset: int = 0
    links: list[Link] = field(default_factory=list)
    stats: Counter[str] = field(default_factory=Counter)

    def __post_init__(self) -> None:
        i = self.index + self.port_offset
        self.sysid = self.index + 1
        self.out = mav.MAVLink(None, srcSystem=self.sysid, srcComponent=1)
        self.links = [
            Link("onboard", bind_udp(OFFBOARD_BASE + i), ("127.0.0.1", OFFBOARD_REMOTE + i)),
            Link("gcs", bind_udp(GCS_BASE + i), ("127.0.0.1", GCS_REMOTE)),
        ]
        self.boot = time.monotonic()
        # the vehicle's local frame, as each PX4 SITL instance has its own: its EKF origin is where it
        # started, so LOCAL_POSITION_NED starts at 0 and LOCAL_NED position setpoints are relative to
        # it; global positions (GLOBAL_POSITION_INT, HOME_POSITION's lat/lon) stay the world's
        self.origin = self.sim.state(self.index).ned_pos.copy()

    def close(self) -> None:
        for link in self.links:
            link.sock.close()

    def _for_me(self, msg: Any) -> bool:
        ts = getattr(msg, "target_system", 0)
        tc = getattr(msg, "target_component", 0)
        if ts not in (0, self.sysid) or tc not in (0, 1):
            self.stats["wrong_target"] += 1
            return False
        return True

    def handle(self, msg: Any, link: Link) -> None:
        kind = msg.get_type()
        if kind not in HANDLED:  # one counter for all: random bytes decode to many message ids
            self.stats["unhandled"] += 1
            return
        self.stats[f"rx_{kind}"] += 1
        if kind == "HEARTBEAT":
            return
        if kind == "SET_POSITION_TARGET_LOCAL_NED":
            if self._for_me(msg):
                if int(msg.coordinate_frame) == mav.MAV_FRAME_LOCAL_NED:  # local frame -> the world's
                    o = self.origin
                    msg.x, msg.y, msg.z = msg.x + o[0], msg.y + o[1], msg.z + o[2]
                if not self.sim.send(self.index, msg):
                    self.stats["setpoint_rejected"] += 1
            return
        if kind == "COMMAND_LONG":
            if self._for_me(msg):
                self._command(msg, link)
            return
        if kind in ("PARAM_REQUEST_LIST", "PARAM_REQUEST_READ", "PARAM_SET"):
            if self._for_me(msg):
                self._param(kind, msg, link)
            return
        if kind == "SET_MODE":
            if msg.target_system not in (0, self.sysid):
                self.stats["wrong_target"] += 1
                return
            main, sub = (msg.custom_mode >> 16) & 0xFF, (msg.custom_mode >> 24) & 0xFF
            nav = nav_from_custom(main, sub)
            ok = nav is not None and self.commander.set_mode(self.index, nav)
            self._ack(link, 176, 0 if ok else 1)

