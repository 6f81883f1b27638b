"""PX4 parameters: names, v1.14 defaults, units, ranges; QGroundControl `.params` files.

Defaults are PX4 v1.14's (see ../shared/reference/px4_cascade.md §6 for each source line). The
table below is the single source of truth: the controllers read their gains from a `Px4Params`
through `vector()`, whose layout is the table's order (`index(name)`).
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

from cacda_bench.errors import UserInputError


@dataclass(frozen=True, slots=True)
class ParamDef:
    """One PX4 parameter: its default, its range, its unit and whether it is an integer."""

    name: str
    default: float
    lo: float
    hi: float
    unit: str
    doc: str
    integer: bool = False


def _p(name: str, default: float, lo: float, hi: float, unit: str, doc: str,
       integer: bool = False) -> ParamDef:
    return ParamDef(name, float(default), float(lo), float(hi), unit, doc, integer)


_INF = math.inf

PARAM_DEFS: tuple[ParamDef, ...] = (
    # mc_pos_control: gains (multicopter_position_control_gain_params.c)
    _p("MPC_XY_P", 0.95, 0.0, 2.0, "1/s", "horizontal position P"),
    _p("MPC_Z_P", 1.0, 0.1, 1.5, "1/s", "vertical position P"),
    _p("MPC_XY_VEL_P_ACC", 1.8, 1.2, 5.0, "1/s", "horizontal velocity P (acceleration out)"),
    _p("MPC_XY_VEL_I_ACC", 0.4, 0.0, 60.0, "1/s^2", "horizontal velocity I"),
    _p("MPC_XY_VEL_D_ACC", 0.2, 0.1, 2.0, "-", "horizontal velocity D"),
    _p("MPC_Z_VEL_P_ACC", 4.0, 2.0, 15.0, "1/s", "vertical velocity P"),
    _p("MPC_Z_VEL_I_ACC", 2.0, 0.2, 3.0, "1/s^2", "vertical velocity I"),
    _p("MPC_Z_VEL_D_ACC", 0.0, 0.0, 2.0, "-", "vertical velocity D"),
    # mc_pos_control: thrust, tilt, velocity limits
    _p("MPC_THR_HOVER", 0.5, 0.1, 0.8, "norm", "hover thrust (initial value for the estimator)"),
    _p("MPC_THR_XY_MARG", 0.3, 0.0, 0.5, "norm", "horizontal thrust margin"),
    _p("MPC_THR_MIN", 0.12, 0.05, 1.0, "norm", "minimum collective thrust in flight"),
    _p("MPC_THR_MAX", 1.0, 0.0, 1.0, "norm", "maximum collective thrust"),
    _p("MPC_TILTMAX_AIR", 45.0, 20.0, 89.0, "deg", "maximum tilt in air"),
    _p("MPC_TILTMAX_LND", 12.0, 10.0, 89.0, "deg", "maximum tilt before takeoff"),
    _p("MPC_XY_VEL_MAX", 12.0, 0.0, 20.0, "m/s", "horizontal speed limit"),
    _p("MPC_Z_VEL_MAX_UP", 3.0, 0.5, 8.0, "m/s", "ascent speed limit"),
    _p("MPC_Z_VEL_MAX_DN", 1.5, 0.5, 4.0, "m/s", "descent speed limit"),
    _p("MPC_VELD_LP", 5.0, 0.0, 10.0, "Hz", "low-pass of the velocity derivative (D term)"),
    _p("MPC_LAND_SPEED", 0.7, 0.6, 4.0, "m/s", "landing descent speed"),
    _p("MPC_TKO_RAMP_T", 3.0, 0.1, 10.0, "s", "takeoff ramp time"),
    _p("MPC_TKO_SPEED", 1.5, 1.0, 5.0, "m/s", "takeoff climb rate"),
    _p("MPC_USE_HTE", 1, 0, 1, "bool", "use the hover thrust estimate", integer=True),
    # mc_hover_thrust_estimator
    _p("HTE_HT_NOISE", 0.0036, 0.0001, 1.0, "norm", "hover thrust process noise"),
    _p("HTE_ACC_GATE", 3.0, 1.0, 10.0, "SD", "innovation gate"),
    _p("HTE_HT_ERR_INIT", 0.1, 0.0, 1.0, "norm", "initial hover thrust uncertainty"),
    _p("HTE_VXY_THR", 10.0, 1.0, 20.0, "m/s", "max horizontal speed for estimation"),
    _p("HTE_VZ_THR", 2.0, 1.0, 10.0, "m/s", "max vertical speed for estimation"),
    # mc_att_control (mc_att_control_params.c, v1.14 values)
    _p("MC_ROLL_P", 6.5, 0.0, 12.0, "1/s", "roll attitude P (6.5 before 2025-06)"),
    _p("MC_PITCH_P", 6.5, 0.0, 12.0, "1/s", "pitch attitude P (6.5 before 2025-06)"),
    _p("MC_YAW_P", 2.8, 0.0, 5.0, "1/s", "yaw attitude P"),
    _p("MC_YAW_WEIGHT", 0.4, 0.0, 1.0, "-", "yaw weight in the attitude law"),
    _p("MC_ROLLRATE_MAX", 220.0, 0.0, 1800.0, "deg/s", "roll rate limit"),
    _p("MC_PITCHRATE_MAX", 220.0, 0.0, 1800.0, "deg/s", "pitch rate limit"),
    _p("MC_YAWRATE_MAX", 200.0, 0.0, 1800.0, "deg/s", "yaw rate limit"),
    # mc_rate_control (mc_rate_control_params.c)
    _p("MC_ROLLRATE_P", 0.15, 0.01, 0.5, "-", "roll rate P"),
    _p("MC_ROLLRATE_I", 0.2, 0.0, _INF, "-", "roll rate I"),
    _p("MC_ROLLRATE_D", 0.003, 0.0, 0.01, "-", "roll rate D"),
    _p("MC_ROLLRATE_FF", 0.0, 0.0, _INF, "-", "roll rate feed-forward"),
    _p("MC_ROLLRATE_K", 1.0, 0.01, 5.0, "-", "roll rate ideal-form gain"),
    _p("MC_RR_INT_LIM", 0.3, 0.0, _INF, "norm", "roll rate integrator limit"),
    _p("MC_PITCHRATE_P", 0.15, 0.01, 0.6, "-", "pitch rate P"),
    _p("MC_PITCHRATE_I", 0.2, 0.0, _INF, "-", "pitch rate I"),
    _p("MC_PITCHRATE_D", 0.003, 0.0, _INF, "-", "pitch rate D"),
    _p("MC_PITCHRATE_FF", 0.0, 0.0, _INF, "-", "pitch rate feed-forward"),
    _p("MC_PITCHRATE_K", 1.0, 0.01, 5.0, "-", "pitch rate ideal-form gain"),
    _p("MC_PR_INT_LIM", 0.3, 0.0, _INF, "norm", "pitch rate integrator limit"),
    _p("MC_YAWRATE_P", 0.2, 0.0, 0.6, "-", "yaw rate P"),
    _p("MC_YAWRATE_I", 0.1, 0.0, _INF, "-", "yaw rate I"),
    _p("MC_YAWRATE_D", 0.0, 0.0, _INF, "-", "yaw rate D"),
    _p("MC_YAWRATE_FF", 0.0, 0.0, _INF, "-", "yaw rate feed-forward"),
    _p("MC_YAWRATE_K", 1.0, 0.0, 5.0, "-", "yaw rate ideal-form gain"),
    _p("MC_YR_INT_LIM", 0.3, 0.0, _INF, "norm", "yaw rate integrator limit"),
    _p("MC_AIRMODE", 0, 0, 2, "enum", "airmode (only 0 = disabled is emulated)", integer=True),
    # sensors
    _p("IMU_GYRO_CUTOFF", 40.0, 0.0, 1000.0, "Hz", "gyro low-pass cutoff"),
    _p("IMU_DGYRO_CUTOFF", 20.0, 0.0, 1000.0, "Hz", "gyro-derivative low-pass cutoff"),
    # commander
    _p("COM_OF_LOSS_T", 1.0, 0.0, 60.0, "s", "offboard signal loss timeout"),
    _p("COM_OBL_RC_ACT", 0, 0, 7, "enum", "offboard loss action (0 = Position: hold)", integer=True),
    _p("COM_SPOOLUP_TIME", 1.0, 0.0, 30.0, "s", "motor spool-up time after arming"),
    _p("COM_DISARM_PRFLT", 10.0, -1.0, 20.0, "s", "auto-disarm if no takeoff"),
    # land_detector (multicopter)
    _p("LNDMC_TRIG_TIME", 1.0, 0.1, 10.0, "s", "time through the three land-detection stages"),
    _p("LNDMC_Z_VEL_MAX", 0.25, 0.0, 10.0, "m/s", "vertical speed below which the vehicle is not moving"),
    _p("LNDMC_XY_VEL_MAX", 1.5, 0.0, 10.0, "m/s", "horizontal speed allowed in the landed state"),
    _p("LNDMC_ROT_MAX", 20.0, 0.0, 360.0, "deg/s", "roll/pitch rate allowed in the landed state"),
    # control allocation geometry (airframe); positions in FRD metres, KM > 0 for CCW
    _p("CA_ROTOR_COUNT", 4, 4, 4, "-", "number of rotors (quadrotors only)", integer=True),
    *(
        d
        for i in range(4)
        for d in (
            _p(f"CA_ROTOR{i}_PX", 0.0, -100.0, 100.0, "m", f"rotor {i} x (forward)"),
            _p(f"CA_ROTOR{i}_PY", 0.0, -100.0, 100.0, "m", f"rotor {i} y (right)"),
            _p(f"CA_ROTOR{i}_PZ", 0.0, -100.0, 100.0, "m", f"rotor {i} z (down)"),
            _p(f"CA_ROTOR{i}_CT", 6.5, 0.0, 100.0, "-", f"rotor {i} thrust coefficient"),
            _p(f"CA_ROTOR{i}_KM", 0.05, -1.0, 1.0, "-", f"rotor {i} moment ratio (+ = CCW)"),
        )
    ),
)

_INDEX: dict[str, int] = {d.name: i for i, d in enumerate(PARAM_DEFS)}
_DEFS: dict[str, ParamDef] = {d.name: d for d in PARAM_DEFS}


def index(name: str) -> int:
    """Position of parameter `name` in `Px4Params.vector()`."""
    return _INDEX[name]


class Px4Params(Mapping[str, float]):
    """An immutable set of PX4 parameter values (defaults overridden by name)."""

    __slots__ = ("_values",)

    def __init__(self, overrides: Mapping[str, float] | None = None, *, source: str = "<dict>"):
        values = {d.name: d.default for d in PARAM_DEFS}
        for name, value in (overrides or {}).items():
            values[name] = _checked(name, float(value), source)
        self._values = values

    def __getitem__(self, name: str) -> float:
        return self._values[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def replace(self, **overrides: float) -> Px4Params:
        """A copy with some values changed (validated as any override)."""
        merged = dict(self._values)
        merged.update(overrides)
        return Px4Params(merged)

    def merged_with_file(self, path: str | Path) -> Px4Params:
        """A copy with the values of a QGroundControl `.params` file applied on top."""
        merged = dict(self._values)
        merged.update(read_params_file(path))
        return Px4Params(merged)

    def vector(self) -> list[float]:
        """All values in table order, for the compiled controllers (see `index`)."""
        return [self._values[d.name] for d in PARAM_DEFS]

    def as_dict(self) -> dict[str, float]:
        return dict(self._values)


def _checked(name: str, value: float, where: str) -> float:
    d = _DEFS.get(name)
    if d is None:
        raise UserInputError(f"{where}: unknown PX4 parameter {name!r}")
    if not math.isfinite(value):
        raise UserInputError(f"{where}: {name} = {value} is not finite")
    if not d.lo <= value <= d.hi:
        raise UserInputError(f"{where}: {name} = {value:g} is outside [{d.lo:g}, {d.hi:g}] {d.unit}")
    if d.integer and value != int(value):
        raise UserInputError(f"{where}: {name} = {value:g} must be an integer")
    if name == "MC_AIRMODE" and value != 0:
        raise UserInputError(f"{where}: MC_AIRMODE = {value:g}: only airmode disabled (0) is emulated")
    return value


_MAV_PARAM_TYPES = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10}  # MAV_PARAM_TYPE_UINT8 .. REAL64
_FLOAT_TYPES = {9, 10}


def read_params_file(path: str | Path) -> dict[str, float]:
    """Read a QGroundControl `.params` file: `vehicle-id component-id NAME value type` per line.

    Lines starting with `#` and blank lines are skipped. Every error names the file and line.
    """
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as exc:
        raise UserInputError(f"{path}: cannot read parameter file ({exc.strerror})") from None
    out: dict[str, float] = {}
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        where = f"{path}:{lineno}"
        fields = line.split()
        if len(fields) != 5:
            raise UserInputError(
                f"{where}: expected 5 fields 'vehicle-id component-id name value type', got {len(fields)}"
            )
        _, _, name, value_s, type_s = fields
        try:
            value = float(value_s)
        except ValueError:
            raise UserInputError(f"{where}: {name}: value {value_s!r} is not a number") from None
        try:
            ptype = int(type_s)
        except ValueError:
            raise UserInputError(f"{where}: {name}: type {type_s!r} is not a MAV_PARAM_TYPE") from None
        if ptype not in _MAV_PARAM_TYPES:
            raise UserInputError(f"{where}: {name}: type {ptype} is not a MAV_PARAM_TYPE")
        d = _DEFS.get(name)
        if d is not None and d.integer and ptype in _FLOAT_TYPES:
            raise UserInputError(f"{where}: {name} is an integer parameter but has float type {ptype}")
        if name in out:
            raise UserInputError(f"{where}: {name} is set twice in the file")
        out[name] = _checked(name, value, where)
    return out
