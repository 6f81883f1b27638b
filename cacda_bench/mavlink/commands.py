"""COMMAND_LONG and SET_MODE in PX4's dialect: arming, modes (PX4's custom_mode encoding), take-off and
landing, message requests and per-link message intervals, each answered with its COMMAND_ACK."""

from __future__ import annotations

import math
from typing import Any

from pymavlink.dialects.v20 import common as mav

from cacda_bench.mavlink.modes import nav_from_custom
from cacda_bench.mavlink.telemetry import MSG_IDS, Telemetry
from cacda_bench.mavlink.transport import STREAMS, Link

# COMMAND_LONG parameters (0-based) read as integers, per command
INTEGER_PARAMS = {176: (0, 1, 2), 511: (0, 1), 512: (0,)}



class Commands(Telemetry):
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

    def _ack(self, link: Link, command: int, result: int) -> None:
        self._send(link, mav.MAVLink_command_ack_message(command, result, 0, 0, 0, 0))

