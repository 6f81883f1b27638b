"""The paper's reward (eqs. 7–10, Table 1) as named terms whose sum is the reward.

r = r_g + r_c + r_w:
- r_g (eq. 8): R_d on arrival (‖p − g‖ < d_g), else k_g·(‖p_prev − g‖ − ‖p − g‖);
- r_c (eq. 9): R_c on collision (d_n ≤ 2R_s or ‖p − B_n‖ ≤ R_s); ln(d_n/d_e)·Δd_n while
  2R_s < d_n < d_e; 0 otherwise. Δd_n is read as the *decrease* of the neighbour distance,
  d_n(t−1) − d_n(t): with ln(d_n/d_e) < 0 inside d_e, closing in is penalised, as the paper's
  text intends (read literally, Δd_n = d_n(t) − d_n(t−1) would reward closing in);
- r_w (eq. 10): −k_w·(|w_z| − w_m) when |w_z| > w_m, else 0.

Ours, off by default (d_c = 0, the paper's reward): eq. 9's shaping for the nearest obstacle too,
ln(d_o/d_c)·(d_o(t−1) − d_o(t)) while R_s < d_o < d_c, added to r_c when no collision, d_o = ‖p − B_n‖.
Eq. 9 penalises closing in on a neighbour at every step but an obstacle only on contact; this gives the
approach to an obstacle the same dense signal. It is the difference of a potential of d_o (to first
order), so it is refunded on leaving: it shapes credit, not what is optimal.

Ours, off by default (k_p = 0, the paper's reward): a proximity penalty, −k_p·(d_p − d_o)/(d_p − R_s)
at every step while R_s < d_o < d_p, added to r_c when no collision: k_p at contact, falling linearly
to 0 at d_p. Unlike the shaping above it is not refunded on leaving: time spent near an obstacle costs,
so it changes what is optimal (a wider berth, a longer path).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from numba import njit

from cacda_bench.errors import UserInputError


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
    d_c: float = 0.0  # m, ours: the obstacle clearance shaping's range (module docstring); 0: off
    k_p: float = 0.0  # ours: the obstacle proximity penalty per step at contact (module docstring); 0: off
    d_p: float = 0.0  # m, ours: the proximity penalty's range


def check_clearance(d_c: float, R_s: float, name: str) -> None:
    """d_c is 0 (off) or a range beyond the safe distance R_s, at most the LiDAR's 10 m."""
    if not (math.isfinite(d_c) and (d_c == 0.0 or R_s < d_c <= 10.0)):
        raise UserInputError(f"{name} {d_c}: expected 0 (off) or a distance in m in ({R_s:g}, 10]")


def check_proximity(k_p: float, d_p: float, R_s: float, name: str) -> None:
    """k_p is 0 (off) or a penalty per step in (0, |R_c|] with a range d_p beyond R_s, at most 10 m."""
    if not (math.isfinite(k_p) and math.isfinite(d_p)):
        raise UserInputError(f"{name} {k_p:g} {d_p:g}: expected finite numbers")
    if k_p == 0.0:
        return
    if not 0.0 < k_p <= 15.0:
        raise UserInputError(f"{name} {k_p:g} {d_p:g}: expected a penalty per step K in (0, 15] (0: off)")
    if not R_s < d_p <= 10.0:
        raise UserInputError(f"{name} {k_p:g} {d_p:g}: expected a range D in m in ({R_s:g}, 10]")


@njit(cache=True)
def goal_term_c(dist_prev: float, dist: float, R_d: float, d_g: float, k_g: float) -> float:
    """Eq. 8 (compiled; shared by the bench and the 2-D trainer)."""
    if dist < d_g:
        return R_d
    return k_g * (dist_prev - dist)


@njit(cache=True)
def collision_term_c(d_n_prev: float, d_n: float, d_obstacle: float, R_c: float, R_s: float,
                     d_e: float, d_obstacle_prev: float = math.inf, d_c: float = 0.0, k_p: float = 0.0,
                     d_p: float = 0.0) -> float:
    """Eq. 9 with Δd_n = d_n(t−1) − d_n(t) (compiled), plus the obstacle clearance shaping when d_c > 0
    and the proximity penalty when k_p > 0."""
    if d_n <= 2.0 * R_s or d_obstacle <= R_s:
        return R_c
    r = 0.0
    if 2.0 * R_s < d_n < d_e and math.isfinite(d_n_prev):
        r += math.log(d_n / d_e) * (d_n_prev - d_n)
    if d_obstacle < d_c and math.isfinite(d_obstacle_prev):
        r += math.log(d_obstacle / d_c) * (d_obstacle_prev - d_obstacle)
    if k_p > 0.0 and d_obstacle < d_p:
        r -= k_p * (d_p - d_obstacle) / (d_p - R_s)
    return r


@njit(cache=True)
def angular_term_c(w_z: float, k_w: float, w_m: float) -> float:
    """Eq. 10 (compiled)."""
    if abs(w_z) > w_m:
        return -k_w * (abs(w_z) - w_m)
    return 0.0


def goal_term(dist_prev: float, dist: float, cfg: RewardConfig) -> float:
    """Eq. 8."""
    return goal_term_c(dist_prev, dist, cfg.R_d, cfg.d_g, cfg.k_g)


def collision_term(d_n_prev: float, d_n: float, d_obstacle: float, cfg: RewardConfig,
                   d_obstacle_prev: float = math.inf) -> float:
    """Eq. 9 with Δd_n = d_n(t−1) − d_n(t); distances in m (math.inf when absent); with cfg.d_c > 0
    also the obstacle clearance shaping (needs the previous obstacle distance); with cfg.k_p > 0 also
    the proximity penalty."""
    return collision_term_c(d_n_prev, d_n, d_obstacle, cfg.R_c, cfg.R_s, cfg.d_e, d_obstacle_prev, cfg.d_c,
                            cfg.k_p, cfg.d_p)


def angular_term(w_z: float, cfg: RewardConfig) -> float:
    """Eq. 10; w_z the commanded yaw rate, rad/s."""
    return angular_term_c(w_z, cfg.k_w, cfg.w_m)


def reward_terms(dist_prev: float, dist: float, d_n_prev: float, d_n: float, d_obstacle: float,
                 w_z: float, cfg: RewardConfig, d_obstacle_prev: float = math.inf) -> dict[str, float]:
    """The three named terms; the reward is `sum(terms.values())`."""
    return {
        "goal": goal_term(dist_prev, dist, cfg),
        "collision": collision_term(d_n_prev, d_n, d_obstacle, cfg, d_obstacle_prev),
        "angular": angular_term(w_z, cfg),
    }


REWARD_TERMS = ("goal", "collision", "angular")
