"""mc_hover_thrust_estimator's ZeroOrderHoverThrustEkf (PX4 v1.14), compiled.

One state, the hover thrust Th (normalized); measurement a_z (NED, m/s²) = g·T/Th − g with T the
collective thrust magnitude. State array `h` (6,): Th, variance, acc variance, residual LPF,
signed innovation-ratio LPF, validity flag.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from cacda_bench.px4.mathlib import ONE_G

H_THR, H_VAR, H_ACC_VAR, H_RES_LPF, H_RATIO_LPF, H_VALID, H_SIZE = 0, 1, 2, 3, 4, 5, 6
_LPF_TAU = 1.0  # s, _lpf_time_constant
_NOISE_TAU = 2.0  # s, _noise_learning_time_constant
_VALID_VAR = 0.0001  # hover_thrust_var below which the estimate is used (std 0.01)


def initial_state(hover_thrust: float, err_init: float) -> np.ndarray:
    h = np.zeros(H_SIZE)
    h[H_THR] = hover_thrust
    h[H_VAR] = err_init * err_init
    h[H_ACC_VAR] = 5.0
    return h


@njit(cache=True)
def update(h: np.ndarray, acc_z: float, thrust: float, dt: float, process_noise: float,
           gate: float) -> None:
    """predict(dt) then fuseAccZ(acc_z, thrust); thrust is the collective magnitude (> 0)."""
    process_var = process_noise * process_noise
    h[H_VAR] += process_var * dt * dt
    th = h[H_THR]
    H = -ONE_G * thrust / (th * th)
    innov_var = max(H * h[H_VAR] * H + h[H_ACC_VAR], h[H_ACC_VAR])
    innov = acc_z - (ONE_G * thrust / th - ONE_G)
    K = h[H_VAR] * H / innov_var
    ratio = innov * innov / (gate * gate * innov_var)
    residual = innov
    if ratio < 1.0:
        h[H_THR] = min(max(th + K * innov, 0.1), 0.9)
        h[H_VAR] = min(max((1.0 - K * H) * h[H_VAR], 1e-10), 1.0)
        residual = acc_z - (ONE_G * thrust / h[H_THR] - ONE_G)
    elif abs(h[H_RATIO_LPF]) > 0.2:
        h[H_VAR] += 1e3 * process_var * dt
    alpha = dt / (_LPF_TAU + dt)
    signed = min(max(ratio if innov >= 0.0 else -ratio, -1.0), 1.0)
    h[H_RES_LPF] = (1.0 - alpha) * h[H_RES_LPF] + alpha * residual
    h[H_RATIO_LPF] = (1.0 - alpha) * h[H_RATIO_LPF] + alpha * signed
    alpha_n = dt / (_NOISE_TAU + dt)
    r = residual - h[H_RES_LPF]
    h[H_ACC_VAR] = min(max((1.0 - alpha_n) * h[H_ACC_VAR] + alpha_n * (r * r + H * h[H_VAR] * H),
                           1.0), 400.0)
    h[H_VALID] = 1.0 if h[H_VAR] < _VALID_VAR else 0.0
