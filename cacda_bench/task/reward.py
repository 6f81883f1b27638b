"""The paper's reward (eqs. 7–10, Table 1) as named terms whose sum is the reward.

r = r_g + r_c + r_w:
- r_g (eq. 8): R_d on arrival (‖p − g‖ < d_g), else k_g·(‖p_prev − g‖ − ‖p − g‖);
- r_c (eq. 9): R_c on collision (d_n ≤ 2R_s or ‖p − B_n‖ ≤ R_s); ln(d_n/d_e)·Δd_n while
  2R_s < d_n < d_e; 0 otherwise. Δd_n is read as the *decrease* of the neighbour distance,
  d_n(t−1) − d_n(t): with ln(d_n/d_e) < 0 inside d_e, closing in is penalised, as the paper's
  text intends (read literally, Δd_n = d_n(t) − d_n(t−1) would reward closing in);
- r_w (eq. 10): −k_w·(|w_z| − w_m) when |w_z| > w_m, else 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class RewardConfig:
    """Table 1."""

    R_d: float = 15.0
    d_g: float = 0.5  # m
    k_g: float = 2.5
    R_c: float = -15.0
    R_s: float = 0.5  # m
    k_w: float = 0.1
    w_m: float = 0.6  # rad/s
    d_e: float = 5.0  # m


def goal_term(dist_prev: float, dist: float, cfg: RewardConfig) -> float:
    """Eq. 8."""
    if dist < cfg.d_g:
        return cfg.R_d
    return cfg.k_g * (dist_prev - dist)


def collision_term(d_n_prev: float, d_n: float, d_obstacle: float, cfg: RewardConfig) -> float:
    """Eq. 9 with Δd_n = d_n(t−1) − d_n(t); distances in m (math.inf when absent)."""
    if d_n <= 2.0 * cfg.R_s or d_obstacle <= cfg.R_s:
        return cfg.R_c
    if 2.0 * cfg.R_s < d_n < cfg.d_e and math.isfinite(d_n_prev):
        return math.log(d_n / cfg.d_e) * (d_n_prev - d_n)
    return 0.0


def angular_term(w_z: float, cfg: RewardConfig) -> float:
    """Eq. 10; w_z the commanded yaw rate, rad/s."""
    if abs(w_z) > cfg.w_m:
        return -cfg.k_w * (abs(w_z) - cfg.w_m)
    return 0.0


def reward_terms(dist_prev: float, dist: float, d_n_prev: float, d_n: float, d_obstacle: float,
                 w_z: float, cfg: RewardConfig) -> dict[str, float]:
    """The three named terms; the reward is `sum(terms.values())`."""
    return {
        "goal": goal_term(dist_prev, dist, cfg),
        "collision": collision_term(d_n_prev, d_n, d_obstacle, cfg),
        "angular": angular_term(w_z, cfg),
    }
