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

from numba import njit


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


@njit(cache=True)
def goal_term_c(dist_prev: float, dist: float, R_d: float, d_g: float, k_g: float) -> float:
    """Eq. 8 (compiled; shared by the bench and the 2-D trainer)."""
    if dist < d_g:
        return R_d
    return k_g * (dist_prev - dist)


@njit(cache=True)
def collision_term_c(d_n_prev: float, d_n: float, d_obstacle: float, R_c: float, R_s: float,
                     d_e: float) -> float:
    """Eq. 9 with Δd_n = d_n(t−1) − d_n(t) (compiled)."""
    if d_n <= 2.0 * R_s or d_obstacle <= R_s:
        return R_c
    if 2.0 * R_s < d_n < d_e and math.isfinite(d_n_prev):
        return math.log(d_n / d_e) * (d_n_prev - d_n)
    return 0.0


@njit(cache=True)
def angular_term_c(w_z: float, k_w: float, w_m: float) -> float:
    """Eq. 10 (compiled)."""
    if abs(w_z) > w_m:
        return -k_w * (abs(w_z) - w_m)
    return 0.0


def goal_term(dist_prev: float, dist: float, cfg: RewardConfig) -> float:
    """Eq. 8."""
    return goal_term_c(dist_prev, dist, cfg.R_d, cfg.d_g, cfg.k_g)


def collision_term(d_n_prev: float, d_n: float, d_obstacle: float, cfg: RewardConfig) -> float:
    """Eq. 9 with Δd_n = d_n(t−1) − d_n(t); distances in m (math.inf when absent)."""
    return collision_term_c(d_n_prev, d_n, d_obstacle, cfg.R_c, cfg.R_s, cfg.d_e)


def angular_term(w_z: float, cfg: RewardConfig) -> float:
    """Eq. 10; w_z the commanded yaw rate, rad/s."""
    return angular_term_c(w_z, cfg.k_w, cfg.w_m)


def reward_terms(dist_prev: float, dist: float, d_n_prev: float, d_n: float, d_obstacle: float,
                 w_z: float, cfg: RewardConfig) -> dict[str, float]:
    """The three named terms; the reward is `sum(terms.values())`."""
    return {
        "goal": goal_term(dist_prev, dist, cfg),
        "collision": collision_term(d_n_prev, d_n, d_obstacle, cfg),
        "angular": angular_term(w_z, cfg),
    }


REWARD_TERMS = ("goal", "collision", "angular")
