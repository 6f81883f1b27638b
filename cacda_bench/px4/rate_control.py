"""PX4's RateControl (lib/rate_control, v1.14): K-PID with saturation-aware anti-windup, compiled.

Ideal form: P = K·P', I = K·I', D = K·D' (MC_*RATE_K); the D term acts on the measured angular
acceleration; the integrator stops growing towards an allocator saturation and its gain fades with
large errors (the 400 deg/s I-factor). Units: rad/s in, normalized torque out. FRD body frame.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# gain layout (4, 3): rows P, I, D, FF per axis; limits (3,)
G_P, G_I, G_D, G_FF = 0, 1, 2, 3
_I_FACTOR_RATE = math.radians(400.0)


def make_gains(p: tuple[float, float, float], i: tuple[float, float, float],
               d: tuple[float, float, float], ff: tuple[float, float, float],
               k: tuple[float, float, float]) -> np.ndarray:
    """(4, 3) gains in PX4's ideal form (K scales P, I and D; not FF)."""
    kk = np.asarray(k, dtype=float)
    return np.stack([kk * np.asarray(p), kk * np.asarray(i), kk * np.asarray(d),
                     np.asarray(ff, dtype=float)])


@njit(cache=True)
def update(rate: np.ndarray, rate_sp: np.ndarray, ang_accel: np.ndarray, gains: np.ndarray,
           int_lim: np.ndarray, integ: np.ndarray, sat_pos: np.ndarray, sat_neg: np.ndarray,
           dt: float, landed: bool, torque_out: np.ndarray) -> None:
    """RateControl::update: torque (3,) from rates; `integ` (3,) updated in place unless landed.

    `sat_pos`/`sat_neg` (3,) bool: the allocator could not deliver more/less torque on that axis.
    """
    for i in range(3):
        e = rate_sp[i] - rate[i]
        torque_out[i] = (gains[G_P, i] * e + integ[i] - gains[G_D, i] * ang_accel[i]
                         + gains[G_FF, i] * rate_sp[i])
        if landed:
            continue
        if sat_pos[i]:
            e = min(e, 0.0)
        if sat_neg[i]:
            e = max(e, 0.0)
        f = e / _I_FACTOR_RATE
        f = max(0.0, 1.0 - f * f)
        r = integ[i] + f * gains[G_I, i] * e * dt
        if math.isfinite(r):
            integ[i] = min(max(r, -int_lim[i]), int_lim[i])
