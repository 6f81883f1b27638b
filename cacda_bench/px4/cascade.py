"""The emulated PX4 cascade and the rotor plant for many vehicles, one physics step at a time.

`step` runs, for every vehicle, in PX4's order: estimates from the MuJoCo state (ground truth,
converted ENU/FLU -> NED/FRD), the position/velocity controller every `pos_div`-th step, then
attitude, rate and allocation every step, then the rotor plant (asymmetric first-order lag on the
rotor speed, thrust k_f·ω², rotor drag and rolling moment) writing `data.ctrl` and
`data.xfrc_applied`. One compiled call per physics step for all vehicles keeps the Python overhead
to a single dispatch (see experiments/bench_rtf.py).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from cacda_bench.px4 import attitude_control, hover_thrust, position_control, rate_control
from cacda_bench.px4.allocation import allocate
from cacda_bench.px4.frames import quat_enu_flu_to_ned_frd, vec_enu_to_ned, vec_flu_to_frd
from cacda_bench.px4.hover_thrust import H_THR, H_VALID
from cacda_bench.px4.layout import (
    C_ALLOC,
    C_ATT,
    C_AXIAL_VMAX,
    C_CMD_OFFSET,
    C_CMD_SCALE,
    C_DGYRO_LPF,
    C_DRAG,
    C_GYRO_LPF,
    C_HTE_GATE,
    C_HTE_NOISE,
    C_HTE_VXY,
    C_HTE_VZ,
    C_INT_LIM,
    C_KF,
    C_LAND_SPEED,
    C_MIX,
    C_POS,
    C_RATE_G,
    C_RATE_LIM,
    C_ROLL_MOM,
    C_ROTOR_DIR,
    C_ROTOR_POS,
    C_TAU_DN,
    C_TAU_UP,
    C_USE_HTE,
    C_VELD_LP,
    C_W_MAX,
    I_BODY,
    I_CTRL,
    I_QPOS,
    I_QVEL,
    MODE_DISARMED,
    MODE_HOLD,
    MODE_LAND,
    X_ACC,
    X_DGYRO,
    X_DGYRO_DELAY,
    X_GYRO,
    X_GYRO_DELAY,
    X_GYRO_RAW_PREV,
    X_HOLD_POS,
    X_HOLD_YAW,
    X_HTE,
    X_IN_AIR,
    X_LIM_THR_MIN,
    X_LIM_TILT,
    X_LIM_VZ_UP,
    X_MODE,
    X_NED_POS,
    X_NED_VEL,
    X_OMEGA,
    X_POS_OUT,
    X_POS_VALID,
    X_PRE_TAKEOFF,
    X_Q,
    X_RATE_INT,
    X_RATE_SP,
    X_SAT_NEG,
    X_SAT_POS,
    X_SP,
    X_THRUST,
    X_TORQUE,
    X_U,
    X_VEL_INT,
    X_VEL_PREV,
)
from cacda_bench.px4.mathlib import quat_to_dcm, quat_yaw
from cacda_bench.px4.position_control import (
    C_HOVER,
    C_THR_MIN,
    C_TILT,
    C_VEL_UP,
    O_ACC,
    O_QD,
    O_THRUST_BODY_Z,
    O_YAWSPEED,
)


def biquad_coefficients(sample_hz: float, cutoff_hz: float) -> np.ndarray:
    """PX4 LowPassFilter2p (2nd-order Butterworth): b0, b1, b2, a1, a2."""
    if cutoff_hz <= 0.0 or cutoff_hz >= sample_hz / 2.0:
        raise ValueError(f"LPF cutoff {cutoff_hz} Hz must lie in (0, {sample_hz / 2} Hz)")
    ohm = math.tan(math.pi * cutoff_hz / sample_hz)
    c = 1.0 + 2.0 * math.cos(math.pi / 4.0) * ohm + ohm * ohm
    b0 = ohm * ohm / c
    a1 = 2.0 * (ohm * ohm - 1.0) / c
    a2 = (1.0 - 2.0 * math.cos(math.pi / 4.0) * ohm + ohm * ohm) / c
    return np.array([b0, 2.0 * b0, b0, a1, a2])


@njit(cache=True)
def _biquad(x: float, delay: np.ndarray, j: int, coef: np.ndarray) -> float:
    """One sample x of channel j; delay holds [d1_0, d1_1, d1_2, d2_0, d2_1, d2_2]."""
    d0 = x - delay[j] * coef[3] - delay[3 + j] * coef[4]
    y = d0 * coef[0] + delay[j] * coef[1] + delay[3 + j] * coef[2]
    delay[3 + j] = delay[j]
    delay[j] = d0
    return y


@njit(cache=True)
def biquad_reset(delay: np.ndarray, value: np.ndarray, coef: np.ndarray) -> None:
    """LowPassFilter2p::reset: delays at the steady state of a constant input `value` (3,)."""
    s = coef[0] + coef[1] + coef[2]
    for j in range(3):
        delay[j] = value[j] / s
        delay[3 + j] = value[j] / s


@njit(cache=True)
def read_estimates(x: np.ndarray, qpos: np.ndarray, qvel: np.ndarray, qa: int, va: int,
                   gyro_raw: np.ndarray) -> None:
    """Ground-truth estimates: local position, velocity, attitude (NED/FRD) and raw gyro (FRD)."""
    vec_enu_to_ned(qpos[qa:qa + 3], x[X_NED_POS:X_NED_POS + 3])
    vec_enu_to_ned(qvel[va:va + 3], x[X_NED_VEL:X_NED_VEL + 3])
    quat_enu_flu_to_ned_frd(qpos[qa + 3:qa + 7], x[X_Q:X_Q + 4])
    vec_flu_to_frd(qvel[va + 3:va + 6], gyro_raw)


@njit(cache=True)
def _position_loop(x: np.ndarray, C: np.ndarray, dt: float) -> None:
    vel = x[X_NED_VEL:X_NED_VEL + 3]
    prev = x[X_VEL_PREV:X_VEL_PREV + 3]
    acc = x[X_ACC:X_ACC + 3]
    alpha = dt / (dt + 1.0 / (2.0 * math.pi * C[C_VELD_LP]))
    for i in range(3):
        acc[i] += alpha * ((vel[i] - prev[i]) / dt - acc[i])  # BlockDerivative with LPF
        prev[i] = vel[i]
    st = np.empty(10)
    st[0:3] = x[X_NED_POS:X_NED_POS + 3]
    st[3:6] = vel
    st[6:9] = acc
    st[9] = quat_yaw(x[X_Q:X_Q + 4])
    sp = x[X_SP:X_SP + 11].copy()
    if x[X_MODE] == MODE_HOLD:
        sp[0:3] = x[X_HOLD_POS:X_HOLD_POS + 3]
        sp[3:9] = np.nan
        sp[9] = x[X_HOLD_YAW]
        sp[10] = np.nan
    elif x[X_MODE] == MODE_LAND:
        sp[:] = np.nan
        sp[0:2] = x[X_HOLD_POS:X_HOLD_POS + 2]
        sp[5] = C[C_LAND_SPEED]
        sp[9] = x[X_HOLD_YAW]
    cfg = C[C_POS:C_POS + 20].copy()
    cfg[C_THR_MIN] = x[X_LIM_THR_MIN]
    cfg[C_TILT] = x[X_LIM_TILT]
    cfg[C_VEL_UP] = x[X_LIM_VZ_UP]
    if x[X_PRE_TAKEOFF] > 0.5:  # Takeoff: before rampup, zero thrust and no integration
        sp[:] = np.nan
        sp[6:9] = (0.0, 0.0, 100.0)
        for j in range(3):
            x[X_VEL_INT + j] = 0.0
    hte = x[X_HTE:X_HTE + 6]
    if C[C_USE_HTE] > 0.5 and hte[H_VALID] > 0.5:
        cfg[C_HOVER] = hte[H_THR]
    out = x[X_POS_OUT:X_POS_OUT + 16]
    ok = position_control.update(sp, st, cfg, x[X_VEL_INT:X_VEL_INT + 3], out, dt)
    x[X_POS_VALID] = 1.0 if ok else 0.0
    if not ok:  # PX4's failsafe setpoint: vxy = 0, vz = 0 (velocity is valid here)
        sp[:] = np.nan
        sp[3:6] = 0.0
        position_control.update(sp, st, cfg, x[X_VEL_INT:X_VEL_INT + 3], out, dt)
    # hover thrust estimator: flying, slow, and thrust known
    thrust = -out[O_THRUST_BODY_Z]
    if (C[C_USE_HTE] > 0.5 and thrust > 0.0 and x[X_IN_AIR] > 0.5
            and math.hypot(vel[0], vel[1]) < C[C_HTE_VXY]
            and abs(vel[2]) < C[C_HTE_VZ]):
        # the hover thrust position control flew with this tick: the estimate once valid, before
        # that MPC_THR_HOVER (PositionControl::_hover_thrust)
        old = cfg[C_HOVER]
        hover_thrust.update(hte, acc[2], thrust, dt, C[C_HTE_NOISE], C[C_HTE_GATE])
        # MulticopterPositionControl calls updateHoverThrust on every valid estimate, the first
        # included: the z integrator absorbs the change, so the thrust stays continuous
        if hte[H_VALID] > 0.5 and hte[H_THR] != old:
            position_control.update_hover_thrust(x[X_VEL_INT:X_VEL_INT + 3], out[O_ACC + 2],
                                                 old, hte[H_THR])


@njit(cache=True)
def _inner_loops(x: np.ndarray, C: np.ndarray, gyro_raw: np.ndarray, dt: float,
                 landed: bool) -> None:
    gyro = x[X_GYRO:X_GYRO + 3]
    dgyro = x[X_DGYRO:X_DGYRO + 3]
    gprev = x[X_GYRO_RAW_PREV:X_GYRO_RAW_PREV + 3]
    gcoef = C[C_GYRO_LPF:C_GYRO_LPF + 5]
    dcoef = C[C_DGYRO_LPF:C_DGYRO_LPF + 5]
    gdel = x[X_GYRO_DELAY:X_GYRO_DELAY + 6]
    ddel = x[X_DGYRO_DELAY:X_DGYRO_DELAY + 6]
    for j in range(3):
        gyro[j] = _biquad(gyro_raw[j], gdel, j, gcoef)
    deriv = np.empty(3)
    for j in range(3):
        deriv[j] = (gyro_raw[j] - gprev[j]) / dt
        gprev[j] = gyro_raw[j]
    for j in range(3):
        dgyro[j] = _biquad(deriv[j], ddel, j, dcoef)
    out = x[X_POS_OUT:X_POS_OUT + 16]
    rates_sp = x[X_RATE_SP:X_RATE_SP + 3]
    attitude_control.update(x[X_Q:X_Q + 4], out[O_QD:O_QD + 4], out[O_YAWSPEED],
                            C[C_ATT:C_ATT + 4], C[C_RATE_LIM:C_RATE_LIM + 3], rates_sp)
    torque = x[X_TORQUE:X_TORQUE + 3]
    sat_pos = x[X_SAT_POS:X_SAT_POS + 3] > 0.5
    sat_neg = x[X_SAT_NEG:X_SAT_NEG + 3] > 0.5
    rate_control.update(gyro, rates_sp, dgyro, C[C_RATE_G:C_RATE_G + 12].reshape(4, 3),
                        C[C_INT_LIM:C_INT_LIM + 3], x[X_RATE_INT:X_RATE_INT + 3], sat_pos,
                        sat_neg, dt, landed, torque)
    c = np.zeros(6)
    c[0:3] = torque
    c[5] = out[O_THRUST_BODY_Z]
    unalloc = np.empty(3)
    allocate(C[C_MIX:C_MIX + 24].reshape(4, 6), C[C_ALLOC:C_ALLOC + 24].reshape(6, 4), c,
             x[X_U:X_U + 4], unalloc)
    for a in range(3):
        x[X_SAT_POS + a] = 1.0 if unalloc[a] > 1.1920929e-07 else 0.0
        x[X_SAT_NEG + a] = 1.0 if unalloc[a] < -1.1920929e-07 else 0.0


@njit(cache=True)
def rotor_speed_update(omega: float, omega_ref: float, dt: float, tau_up: float,
                       tau_dn: float) -> float:
    """Gazebo's FirstOrderFilter, exact for a held reference: separate up/down time constants."""
    tau = tau_up if omega_ref > omega else tau_dn
    a = math.exp(-dt / tau)
    return a * omega + (1.0 - a) * omega_ref


@njit(cache=True)
def _plant(x: np.ndarray, C: np.ndarray, qpos: np.ndarray, qvel: np.ndarray, qa: int, va: int,
           ctrl: np.ndarray, ca: int, xfrc: np.ndarray, body: int, armed: bool,
           dt: float) -> None:
    R = np.empty((3, 3))
    quat_to_dcm(qpos[qa + 3:qa + 7], R)  # FLU body -> ENU world
    v = qvel[va:va + 3]  # world linear velocity of the body origin
    w_b = qvel[va + 3:va + 6]  # body angular velocity, FLU
    zb = R[:, 2]
    f_tot = np.zeros(3)
    m_tot = np.zeros(3)
    for i in range(4):
        ref = C[C_CMD_SCALE] * x[X_U + i] + C[C_CMD_OFFSET] if armed else 0.0
        ref = min(ref, C[C_W_MAX])
        w = rotor_speed_update(x[X_OMEGA + i], ref, dt, C[C_TAU_UP], C[C_TAU_DN])
        x[X_OMEGA + i] = w
        r = C[C_ROTOR_POS + 3 * i:C_ROTOR_POS + 3 * i + 3]
        # rotor point velocity, world: v + R (ω_b × r)
        wx = w_b[1] * r[2] - w_b[2] * r[1]
        wy = w_b[2] * r[0] - w_b[0] * r[2]
        wz = w_b[0] * r[1] - w_b[1] * r[0]
        vr = np.empty(3)
        for k in range(3):
            vr[k] = v[k] + R[k, 0] * wx + R[k, 1] * wy + R[k, 2] * wz
        v_ax = vr[0] * zb[0] + vr[1] * zb[1] + vr[2] * zb[2]
        scalar = min(max(1.0 - v_ax / C[C_AXIAL_VMAX], 0.0), 1.0)
        thrust = C[C_KF] * w * abs(w) * scalar
        x[X_THRUST + i] = thrust
        ctrl[ca + i] = thrust
        rw = np.empty(3)  # rotor position relative to the CoM, world
        for k in range(3):
            rw[k] = R[k, 0] * r[0] + R[k, 1] * r[1] + R[k, 2] * r[2]
        for k in range(3):
            vp = vr[k] - v_ax * zb[k]
            fd = -abs(w) * C[C_DRAG] * vp
            f_tot[k] += fd
            m_tot[k] += -abs(w) * C[C_ROTOR_DIR + i] * C[C_ROLL_MOM] * vp
            vr[k] = fd  # reuse as the drag force for the moment arm below
        m_tot[0] += rw[1] * vr[2] - rw[2] * vr[1]
        m_tot[1] += rw[2] * vr[0] - rw[0] * vr[2]
        m_tot[2] += rw[0] * vr[1] - rw[1] * vr[0]
    for k in range(3):
        xfrc[body, k] = f_tot[k]
        xfrc[body, 3 + k] = m_tot[k]


@njit(cache=True)
def step(k: int, pos_div: int, inner_div: int, dt: float, X: np.ndarray, C: np.ndarray,
         I: np.ndarray, qpos: np.ndarray, qvel: np.ndarray, ctrl: np.ndarray,
         xfrc: np.ndarray) -> None:
    """Physics step k's share of autopilot and plant for every vehicle (rows of X and I).

    The inner loops run when k % inner_div == 0, the position loop when k % pos_div == 0
    (pos_div a multiple of inner_div), the plant every step of dt seconds.
    """
    gyro_raw = np.empty(3)
    for n in range(X.shape[0]):
        x = X[n]
        qa, va = I[n, I_QPOS], I[n, I_QVEL]
        read_estimates(x, qpos, qvel, qa, va, gyro_raw)
        armed = x[X_MODE] != MODE_DISARMED
        if armed:
            if k % pos_div == 0:
                _position_loop(x, C, dt * pos_div)
            if k % inner_div == 0:
                _inner_loops(x, C, gyro_raw, dt * inner_div, x[X_PRE_TAKEOFF] > 0.5)
        else:
            for j in range(3):
                x[X_VEL_INT + j] = 0.0
                x[X_RATE_INT + j] = 0.0
            for j in range(4):
                x[X_U + j] = 0.0
        _plant(x, C, qpos, qvel, qa, va, ctrl, I[n, I_CTRL], xfrc, I[n, I_BODY], armed, dt)
