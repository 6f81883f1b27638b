"""The parameter protocol: PARAM_REQUEST_LIST / _READ / PARAM_SET over the bench's PX4 parameters, integers
sent bytewise in the float field as PX4 does; a value out of range is refused and the value in force sent
back."""

from __future__ import annotations

import struct
from typing import Any

from pymavlink.dialects.v20 import common as mav

from cacda_bench.errors import UserInputError
from cacda_bench.mavlink.transport import EndpointState, Link
from cacda_bench.px4.params import PARAM_DEFS


class Parameters(EndpointState):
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

