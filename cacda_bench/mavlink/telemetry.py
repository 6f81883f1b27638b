"""The endpoint's telemetry: PX4's onboard-mode streams at their rates per link, each message made once per
tick from the vehicle's state (positions in the vehicle's local frame, global ones from PX4 SITL's home).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import common as mav

from cacda_bench.mavlink.modes import custom_mode
from cacda_bench.mavlink.transport import EndpointState
from cacda_bench.px4.commander import yaw_of
from cacda_bench.px4.mathlib import euler_from_quat

HOME_LAT, HOME_LON, HOME_ALT = 47.397742, 8.545594, 488.0  # PX4 SITL's default home (Zurich)
EARTH_R = 6371000.0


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




class Telemetry(EndpointState):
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
        i, x, s = self.index, self.sim.state(self.index), self.commander.v[self.index]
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
        q = x.quat
        rates = x.gyro
        if name == "ATTITUDE":
            r, p, y = euler_from_quat(q)
            return mav.MAVLink_attitude_message(self._ms(), r, p, y, *rates)
        if name == "ATTITUDE_QUATERNION":
            return mav.MAVLink_attitude_quaternion_message(self._ms(), *q, *rates, [0, 0, 0, 0])
        p_ned = x.ned_pos
        v_ned = x.ned_vel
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
