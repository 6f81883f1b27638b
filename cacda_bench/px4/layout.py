"""Named layouts of the compiled cascade's arrays: per-vehicle state `X` and configuration `C`.

Each vehicle's row of `X` holds its autopilot state and its "uORB topics" (the last published
setpoints). The compiled cascade indexes it by these offsets; everything else reads and writes it by
name through `StateView` (`Sim.state(i)`: e.g. `.quat`, `.setpoint`, `.mode`).
"""

from __future__ import annotations

from typing import Any

import numpy as np

# ---- per-vehicle state X (n, X_SIZE) -------------------------------------------------------
X_MODE = 0  # MODE_* below
X_SP = 1  # trajectory_setpoint (11): pos, vel, acc (NED), yaw, yawspeed; NaN = not controlled
X_VEL_INT = 12  # velocity integrator (3), m/s^2
X_RATE_INT = 15  # rate integrator (3), normalized torque
X_VEL_PREV = 18  # previous velocity sample (3), m/s NED
X_ACC = 21  # 5 Hz-filtered acceleration (3), m/s^2 NED (D-term input)
X_GYRO_DELAY = 24  # 2-pole LPF delay elements (2 x 3)
X_DGYRO_DELAY = 30  # 2-pole LPF delay elements of the derivative (2 x 3)
X_GYRO_RAW_PREV = 36  # previous raw gyro (3), rad/s FRD
X_GYRO = 39  # filtered gyro (3), rad/s FRD
X_DGYRO = 42  # filtered angular acceleration (3), rad/s^2 FRD
X_HTE = 45  # hover thrust estimator (6), see hover_thrust.H_*
X_SAT_POS = 51  # allocator saturation flags (3), 1.0 = saturated
X_SAT_NEG = 54
X_POS_OUT = 57  # position-control output (16), see position_control.O_*
X_RATE_SP = 73  # vehicle_rates_setpoint (3), rad/s FRD
X_TORQUE = 76  # vehicle_torque_setpoint (3), normalized
X_U = 79  # actuator_motors (4), [0, 1]
X_OMEGA = 83  # rotor speeds (4), rad/s (plant)
X_THRUST = 87  # rotor thrusts (4), N (plant)
X_POS_VALID = 91  # 1.0 when the last position-control update was valid
X_NED_POS = 92  # vehicle_local_position (3), m NED
X_NED_VEL = 95  # (3), m/s NED
X_Q = 98  # vehicle_attitude (4), FRD -> NED
X_HOLD_POS = 102  # failsafe hold position (3), m NED
X_HOLD_YAW = 105  # failsafe hold heading, rad
# takeoff state machine's limits, written by the commander (px4/commander.py), read by the
# position loop: MPC_THR_MIN (0 until "flight"), the tilt limit (MPC_TILTMAX_LND until
# "flight"), the upward velocity limit (the takeoff ramp), and 1.0 while the takeoff state is
# before rampup (zero thrust setpoint, integrators reset: motors idle)
X_LIM_THR_MIN = 106
X_LIM_TILT = 107  # rad
X_LIM_VZ_UP = 108  # m/s
X_PRE_TAKEOFF = 109
X_IN_AIR = 110  # 1.0 when the land detector says airborne: the hover-thrust estimator runs
X_SIZE = 111

MODE_DISARMED = 0.0
MODE_OFFBOARD = 1.0
MODE_HOLD = 2.0  # hold a position (Hold / Position without sticks / offboard-loss failsafe)
MODE_LAND = 3.0  # AUTO.LAND: hold xy, descend at MPC_LAND_SPEED

# ---- configuration C (C_SIZE,) ------------------------------------------------------------
C_POS = 0  # position control (20), see position_control.C_*
C_ATT = 20  # attitude gains (4)
C_RATE_LIM = 24  # rate limits (3), rad/s
C_RATE_G = 27  # rate gains (4 x 3)
C_INT_LIM = 39  # rate integrator limits (3)
C_MIX = 42  # normalized mix (4 x 6)
C_ALLOC = 66  # allocated-control matrix (6 x 4)
C_GYRO_LPF = 90  # biquad b0, b1, b2, a1, a2
C_DGYRO_LPF = 95
C_VELD_LP = 100  # Hz
C_HTE_NOISE = 101
C_HTE_GATE = 102
C_HTE_VXY = 103
C_HTE_VZ = 104
C_USE_HTE = 105
C_KF = 106  # N/(rad/s)^2
C_TAU_UP = 107  # s
C_TAU_DN = 108  # s
C_W_MAX = 109  # rad/s
C_CMD_SCALE = 110  # rad/s per unit u
C_CMD_OFFSET = 111  # rad/s when armed at u = 0
C_DRAG = 112  # rotor drag coefficient, N/(rad/s)/(m/s)
C_ROLL_MOM = 113  # rolling moment coefficient, N m/(rad/s)/(m/s)
C_ROTOR_POS = 114  # rotor positions (4 x 3), m FLU, relative to the base body's CoM
C_ROTOR_DIR = 126  # +1 CCW, -1 CW (4)
C_AXIAL_VMAX = 130  # m/s at which thrust vanishes (Gazebo: 25)
C_LAND_SPEED = 131  # m/s, MPC_LAND_SPEED
C_SIZE = 132

# ---- per-vehicle MuJoCo addresses I (n, I_SIZE) -------------------------------------------
I_QPOS, I_QVEL, I_BODY, I_CTRL, I_SIZE = 0, 1, 2, 3, 4


class _Columns:
    """A named block of X's columns, read and written through a `StateView` (numpy views: writes go
    into X). `size` None: one column (a number for one vehicle's row, a vector for all rows)."""

    def __init__(self, start: int, size: int | None = None) -> None:
        self.key: int | slice = start if size is None else slice(start, start + size)

    def __get__(self, view: StateView, owner: type | None = None) -> Any:
        return view.x[self.key] if view.x.ndim == 1 else view.x[:, self.key]

    def __set__(self, view: StateView, value: Any) -> None:
        if view.x.ndim == 1:
            view.x[self.key] = value
        else:
            view.x[:, self.key] = value


class StateView:
    """Named views of the flat state: `StateView(X)` for every vehicle (leading axis the vehicle),
    `StateView(X[i])` for vehicle i. Outside the compiled cascade, code reads and writes X through these
    names instead of slicing it (`Sim.state`)."""

    __slots__ = ("x",)

    def __init__(self, x: np.ndarray) -> None:
        self.x = x

    mode = _Columns(X_MODE)  # MODE_*
    setpoint = _Columns(X_SP, X_VEL_INT - X_SP)  # trajectory_setpoint (11)
    vel_prev = _Columns(X_VEL_PREV, 3)
    gyro_delay = _Columns(X_GYRO_DELAY, 6)
    dgyro_delay = _Columns(X_DGYRO_DELAY, 6)
    gyro = _Columns(X_GYRO, 3)  # filtered, rad/s FRD
    hover_thrust = _Columns(X_HTE, X_SAT_POS - X_HTE)  # the estimator's state, hover_thrust.H_*
    pos_out = _Columns(X_POS_OUT, X_RATE_SP - X_POS_OUT)  # position control's output, position_control.O_*
    motors = _Columns(X_U, 4)  # actuator_motors, [0, 1]
    rotor_speeds = _Columns(X_OMEGA, 4)  # rad/s
    actuation = _Columns(X_U, 8)  # motors and rotor speeds together
    ned_pos = _Columns(X_NED_POS, 3)  # vehicle_local_position, m NED
    ned_vel = _Columns(X_NED_VEL, 3)
    quat = _Columns(X_Q, 4)  # vehicle_attitude
    hold_pos = _Columns(X_HOLD_POS, 3)
    hold_yaw = _Columns(X_HOLD_YAW)
    lim_thr_min = _Columns(X_LIM_THR_MIN)
    lim_tilt = _Columns(X_LIM_TILT)
    lim_vz_up = _Columns(X_LIM_VZ_UP)
    pre_takeoff = _Columns(X_PRE_TAKEOFF)
    in_air = _Columns(X_IN_AIR)


# StateView's names, in the order of their blocks
STATE_NAMES: tuple[str, ...] = tuple(n for n, f in vars(StateView).items() if isinstance(f, _Columns))
