"""The autopilot topics of the MCAP sink as packed ULog-like structs (a uint64 timestamp in us, then
float32 fields; the ros1msg encoding): which cascade-state columns feed each topic, the message
definitions, and the packing of a whole chunk of ticks at once."""

from __future__ import annotations

import numpy as np

from cacda_bench.px4 import layout

PX4_FIELDS = {
    "local_position": {k: "number" for k in ("x", "y", "z", "vx", "vy", "vz", "heading")},
    "attitude_setpoint": {k: "number" for k in ("q_d_w", "q_d_x", "q_d_y", "q_d_z", "thrust_body_z")},
    "rates_setpoint": {k: "number" for k in ("roll", "pitch", "yaw")},
    "actuator_motors": {k: "number" for k in ("m0", "m1", "m2", "m3")},
}


_PX4_COLUMNS = {  # cascade-state columns of each topic's fields (local_position's heading is computed)
    "local_position": np.r_[layout.X_NED_POS : layout.X_NED_POS + 3, layout.X_NED_VEL : layout.X_NED_VEL + 3],
    "attitude_setpoint": np.arange(layout.X_POS_OUT + 11, layout.X_POS_OUT + 16),
    "rates_setpoint": np.arange(layout.X_RATE_SP, layout.X_RATE_SP + 3),
    "actuator_motors": np.arange(layout.X_U, layout.X_U + 4),
}
PX4_COLUMNS_ALL = np.concatenate([*_PX4_COLUMNS.values(), np.arange(layout.X_Q, layout.X_Q + 4)])
_PX4_AT: dict[str, np.ndarray] = {}  # each topic's columns within X[:, PX4_COLUMNS_ALL]
_k = 0
for _name, _cols in _PX4_COLUMNS.items():
    _PX4_AT[_name] = np.arange(_k, _k + len(_cols))
    _k += len(_cols)
_Q_AT = np.arange(_k, _k + 4)


PX4_DOC = {
    "local_position": "vehicle_local_position (subset): m and m/s NED, heading rad",
    "attitude_setpoint": "vehicle_attitude_setpoint (subset): q_d FRD -> NED, normalized thrust",
    "rates_setpoint": "vehicle_rates_setpoint (subset): rad/s FRD",
    "actuator_motors": "actuator_motors: normalized motor commands in [0, 1]",
}


def px4_msg_definition(name: str) -> str:
    """The topic as a packed struct, ULog-style: uint64 timestamp (us) then float32 fields."""
    return "\n".join([f"# PX4 {PX4_DOC[name]}", "uint64 timestamp  # us of sim time (PX4's hrt clock)",
                      *[f"float32 {k}" for k in PX4_FIELDS[name]]]) + "\n"


def _px4_dtype(name: str) -> np.dtype:
    return np.dtype([("timestamp", "<u8"), *[(k, "<f4") for k in PX4_FIELDS[name]]])


def px4_structs(xs: np.ndarray, times: np.ndarray, name: str) -> tuple[bytes, int]:
    """Packed messages of every tick and vehicle from X[..., PX4_COLUMNS_ALL] of shape (T, n, ...):
    one buffer (tick-major) and the size of one message."""
    cols = xs[:, :, _PX4_AT[name]]
    if name == "local_position":
        qq = xs[:, :, _Q_AT]
        heading = np.arctan2(2 * (qq[..., 0] * qq[..., 3] + qq[..., 1] * qq[..., 2]),
                             1 - 2 * (qq[..., 2] ** 2 + qq[..., 3] ** 2))
        cols = np.concatenate([cols, heading[..., None]], axis=2)
    dt = _px4_dtype(name)
    out = np.empty(cols.shape[:2], dtype=dt)
    out["timestamp"] = np.round(np.asarray(times) * 1e6).astype(np.uint64)[:, None]
    for k, field in enumerate(PX4_FIELDS[name]):
        out[field] = cols[..., k]
    return out.tobytes(), dt.itemsize

