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

import math
import socket
import struct
import time
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import common as mav

from cacda_bench.errors import UserInputError
from cacda_bench.px4 import layout
from cacda_bench.px4.mathlib import euler_from_quat
from cacda_bench.px4.params import PARAM_DEFS
from cacda_bench.sim.commander import Commander, yaw_of
from cacda_bench.sim.world import Sim

HOME_LAT, HOME_LON, HOME_ALT = 47.397742, 8.545594, 488.0  # PX4 SITL's default home (Zurich)
EARTH_R = 6371000.0
OFFBOARD_BASE, OFFBOARD_REMOTE, GCS_BASE, GCS_REMOTE = 14580, 14540, 18570, 14550

# PX4 custom_mode: main << 16 | sub << 24 (px4_custom_mode.h)
MAIN = {"MANUAL": 1, "ALTCTL": 2, "POSCTL": 3, "AUTO": 4, "OFFBOARD": 6}
AUTO_SUB = {"AUTO.TAKEOFF": 2, "AUTO.LOITER": 3, "AUTO.LAND": 6}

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
MSG_IDS = {
    "HEARTBEAT": 0,
    "SYS_STATUS": 1,
    "ATTITUDE": 30,
    "ATTITUDE_QUATERNION": 31,
    "LOCAL_POSITION_NED": 32,
    "GLOBAL_POSITION_INT": 33,
    "ALTITUDE": 141,
    "AUTOPILOT_VERSION": 148,
    "HOME_POSITION": 242,
    "EXTENDED_SYS_STATE": 245,
}
# SYS_STATUS sensor bits: gyro, accel, mag, abs pressure, GPS, angular rate, attitude,
# xy position, z/altitude, motor outputs, AHRS, pre-arm check
SENSORS = 1 | 2 | 4 | 8 | 32 | 1024 | 2048 | 4096 | 8192 | 32768 | (1 << 21) | (1 << 28)
PREARM = 1 << 28


def custom_mode(nav: str) -> int:
    if nav.startswith("AUTO."):
        return (MAIN["AUTO"] << 16) | (AUTO_SUB[nav] << 24)
    return MAIN[nav] << 16


def nav_from_custom(main: int, sub: int) -> str | None:
    if main == MAIN["OFFBOARD"]:
        return "OFFBOARD"
    if main == MAIN["POSCTL"]:
        return "POSCTL"
    if main == MAIN["AUTO"]:
        return {v: k for k, v in AUTO_SUB.items()}.get(sub)
    return None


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


# messages the endpoint acts on (each counted as rx_<name>; any other is counted as "unhandled")
HANDLED = frozenset({"HEARTBEAT", "SET_POSITION_TARGET_LOCAL_NED", "COMMAND_LONG", "PARAM_REQUEST_LIST",
                     "PARAM_REQUEST_READ", "PARAM_SET", "SET_MODE"})
# COMMAND_LONG parameters (0-based) read as integers, per command
INTEGER_PARAMS = {176: (0, 1, 2), 511: (0, 1), 512: (0,)}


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


@dataclass
class VehicleEndpoint:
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
        self.origin = self.sim.X[self.index, layout.X_NED_POS:layout.X_NED_POS + 3].copy()

    def close(self) -> None:
        for link in self.links:
            link.sock.close()

    # ------------------------------------------------------------------------- receiving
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

    def _command(self, msg: Any, link: Link) -> None:
        c, i = int(msg.command), self.index
        params = [msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7]
        # the parameters read as integers must be finite (NaN or inf is "no value" for the others)
        if not all(math.isfinite(params[k]) for k in INTEGER_PARAMS.get(c, ())):
            self.stats["non_finite"] += 1
            return self._ack(link, c, 2)  # MAV_RESULT_DENIED
        if c == 400:  # MAV_CMD_COMPONENT_ARM_DISARM
            force = abs(params[1] - 21196) < 0.5
            if params[0] not in (0.0, 1.0):
                self.stats["out_of_range"] += 1
                return self._ack(link, c, 2)
            ok = self.commander.arm(i, force) if params[0] == 1.0 else self.commander.disarm(i, force)
            return self._ack(link, c, 0 if ok else 1)
        if c == 176:  # MAV_CMD_DO_SET_MODE
            if not int(params[0]) & 1:
                self.stats["out_of_range"] += 1
                return self._ack(link, c, 2)
            nav = nav_from_custom(int(params[1]), int(params[2]))
            ok = nav is not None and self.commander.set_mode(i, nav)
            return self._ack(link, c, 0 if ok else 1)
        if c == 22:  # MAV_CMD_NAV_TAKEOFF
            ok = self.commander.v[i].armed and self.commander.set_mode(i, "AUTO.TAKEOFF")
            return self._ack(link, c, 0 if ok else 1)
        if c == 21:  # MAV_CMD_NAV_LAND
            return self._ack(link, c, 0 if self.commander.set_mode(i, "AUTO.LAND") else 1)
        if c in (512, 520):  # REQUEST_MESSAGE, REQUEST_AUTOPILOT_CAPABILITIES
            wanted = 148 if c == 520 else int(params[0])
            if wanted == MSG_IDS["AUTOPILOT_VERSION"]:
                self._ack(link, c, 0)
                return self._send(link, self._autopilot_version())
            if wanted == MSG_IDS["HOME_POSITION"]:
                self._ack(link, c, 0)
                return self._send(link, self._home_position())
            names = {v: k for k, v in MSG_IDS.items()}
            if wanted in names and names[wanted] in STREAMS:
                self._ack(link, c, 0)
                return self._send(link, self._make(names[wanted]))
            return self._ack(link, c, 2)
        if c == 511:  # SET_MESSAGE_INTERVAL
            names = {v: k for k, v in MSG_IDS.items()}
            name = names.get(int(params[0]))
            if name in STREAMS and math.isfinite(params[1]):
                rates = link.rates
                rates[name] = 0.0 if params[1] < 0 else (1e6 / params[1] if params[1] > 0 else STREAMS[name])
                return self._ack(link, c, 0)
            return self._ack(link, c, 2)
        self.stats["unsupported_command"] += 1
        self._ack(link, c, 3)  # MAV_RESULT_UNSUPPORTED

    # ---------------------------------------------------------------------- parameters
    def _param_value(self, index: int) -> Any:
        d = PARAM_DEFS[index]
        v = self.sim.params[d.name]
        if (
            d.integer
        ):  # PX4 sends INT32 bytewise in the float field (MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE)
            value, ptype = struct.unpack("<f", struct.pack("<i", int(v)))[0], 6
        else:
            value, ptype = float(v), 9
        return mav.MAVLink_param_value_message(d.name.encode(), value, ptype, len(PARAM_DEFS), index)

    def _param(self, kind: str, msg: Any, link: Link) -> None:
        names = [d.name for d in PARAM_DEFS]
        if kind == "PARAM_REQUEST_LIST":
            for k in range(len(PARAM_DEFS)):
                self._send(link, self._param_value(k))
            return
        pid = msg.param_id.decode() if isinstance(msg.param_id, bytes) else str(msg.param_id)
        pid = pid.rstrip("\x00")
        if kind == "PARAM_REQUEST_READ":
            k = msg.param_index if msg.param_index >= 0 else (names.index(pid) if pid in names else -1)
            if 0 <= k < len(names):
                self._send(link, self._param_value(k))
            else:
                self.stats["unknown_param"] += 1
            return
        if pid not in names:  # PARAM_SET of a parameter we do not have: PX4 answers nothing
            self.stats["unknown_param"] += 1
            return
        d = PARAM_DEFS[names.index(pid)]
        value = (
            struct.unpack("<i", struct.pack("<f", msg.param_value))[0]
            if d.integer and msg.param_type in (1, 2, 3, 4, 5, 6)
            else float(msg.param_value)
        )
        try:
            self.sim.set_params({pid: value})
        except UserInputError:
            self.stats["out_of_range"] += 1
        self._send(link, self._param_value(names.index(pid)))  # the value in force

    def _ack(self, link: Link, command: int, result: int) -> None:
        self._send(link, mav.MAVLink_command_ack_message(command, result, 0, 0, 0, 0))

    def _send(self, link: Link, msg: Any) -> None:
        try:
            buf = msg.pack(self.out)
            self.out.seq = (self.out.seq + 1) % 256
            link.sock.sendto(buf, link.remote)
            if link.peer is not None and link.peer != link.remote:
                link.sock.sendto(buf, link.peer)
        except OSError:
            self.stats["send_errors"] += 1

    # ------------------------------------------------------------------------- telemetry
    def stream(self) -> None:
        t = self.sim.time
        made: dict[str, Any] = {}  # one message per stream and tick, whatever links send it
        for link in self.links:
            for name, rate in link.rates.items():
                if rate <= 0.0:
                    continue
                due = link.next_due.get(name, 0.0)
                if t + 1e-9 >= due:
                    link.next_due[name] = max(due + 1.0 / rate, t)
                    if name not in made:
                        made[name] = self._make(name)
                    self._send(link, made[name])

    def _ms(self) -> int:
        return int(self.sim.time * 1000) & 0xFFFFFFFF

    def _make(self, name: str) -> Any:
        i, x, s = self.index, self.sim.X[self.index], self.commander.v[self.index]
        if name == "HEARTBEAT":
            base = 1 | (128 if s.armed else 0) | 16 | 8 | (4 if s.nav.startswith("AUTO") else 0)
            status = 4 if s.armed else 3
            if s.failsafe:
                status = 5
            return mav.MAVLink_heartbeat_message(2, 12, base, custom_mode(s.nav), status, 3)
        if name == "SYS_STATUS":
            health = SENSORS if s.landed or s.armed else SENSORS & ~PREARM
            return mav.MAVLink_sys_status_message(
                SENSORS, SENSORS, health, 100, 16000, -1, 100, 0, 0, 0, 0, 0, 0
            )
        q = x[layout.X_Q : layout.X_Q + 4]
        rates = x[layout.X_GYRO : layout.X_GYRO + 3]
        if name == "ATTITUDE":
            r, p, y = euler_from_quat(q)
            return mav.MAVLink_attitude_message(self._ms(), r, p, y, *rates)
        if name == "ATTITUDE_QUATERNION":
            return mav.MAVLink_attitude_quaternion_message(self._ms(), *q, *rates, [0, 0, 0, 0])
        p_ned = x[layout.X_NED_POS : layout.X_NED_POS + 3]
        v_ned = x[layout.X_NED_VEL : layout.X_NED_VEL + 3]
        if name == "LOCAL_POSITION_NED":
            return mav.MAVLink_local_position_ned_message(self._ms(), *(p_ned - self.origin), *v_ned)
        lat, lon = self._geodetic(p_ned)
        if name == "GLOBAL_POSITION_INT":
            hdg = int(math.degrees(yaw_of(self.sim, i)) % 360 * 100)
            return mav.MAVLink_global_position_int_message(
                self._ms(),
                int(lat * 1e7),
                int(lon * 1e7),
                int((HOME_ALT - p_ned[2]) * 1000),
                int((s.home[2] - p_ned[2]) * 1000),
                *(int(v * 100) for v in v_ned),
                hdg,
            )
        if name == "ALTITUDE":
            amsl = HOME_ALT - p_ned[2]
            rel = s.home[2] - p_ned[2]
            local = self.origin[2] - p_ned[2]
            return mav.MAVLink_altitude_message(self._ms() * 1000, amsl, amsl, local, rel, local, -p_ned[2])
        if name == "EXTENDED_SYS_STATE":
            return mav.MAVLink_extended_sys_state_message(0, self.commander.landed_state(i))
        if name == "HOME_POSITION":
            return self._home_position()
        raise KeyError(name)

    def _geodetic(self, p_ned: np.ndarray) -> tuple[float, float]:
        lat = HOME_LAT + math.degrees(p_ned[0] / EARTH_R)
        lon = HOME_LON + math.degrees(p_ned[1] / (EARTH_R * math.cos(math.radians(HOME_LAT))))
        return lat, lon

    def _home_position(self) -> Any:
        h = self.commander.v[self.index].home
        lat, lon = self._geodetic(np.asarray(h))
        alt_mm = int((HOME_ALT - h[2]) * 1000)
        loc = np.asarray(h) - self.origin
        return mav.MAVLink_home_position_message(
            int(lat * 1e7), int(lon * 1e7), alt_mm, *loc, [1, 0, 0, 0], 0, 0, 0
        )

    def _autopilot_version(self) -> Any:
        caps = 1 | 2 | 4 | 8 | 16 | 32 | 64 | 128 | 256 | 1024 | 2048 | 4096 | 8192 | 16384 | 32768 | 65536
        flight_sw = (1 << 24) | (14 << 16) | (0 << 8) | 255  # v1.14.0 release
        return mav.MAVLink_autopilot_version_message(
            caps, flight_sw, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0, 0, 1000 + self.sysid
        )
