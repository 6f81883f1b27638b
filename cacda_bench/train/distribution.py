"""The policy's action distribution as the 2-D simulator executes it: a censored Gaussian.

The actor's means are μ = [sigmoid, tanh] of its head; a sample μ + σ·ε (σ set, not learned) is
clipped by the simulator to eq. 6's box [0, 1] × [-1, 1]. The executed action therefore has, per
dimension, a point mass at each bound (the Gaussian's tail beyond it) and the Gaussian density
inside. Scoring the unclipped sample instead (learner version 1) credits an advantage to a speed
the simulator never flew: samples above 1 m/s keep pushing the sigmoid's pre-activation up long
after the executed speed stopped changing. The paper is silent on this; this is our choice.

- `log_prob(mean, action, sigma)`: log-likelihood of the executed (clipped) action, summed over
  the two dimensions: log Φ((lo - μ)/σ) at the low bound, log Φ((μ - hi)/σ) at the high bound,
  the normal log-density inside.
- `kl(mean_old, mean_new, sigma)`: KL(π_old ‖ π_new) of two censored Gaussians with the same σ,
  in closed form (Algorithm 1's KL between the policies' action distributions). Per dimension,
  with Δ = μ_old − μ_new, α = (lo − μ_old)/σ, β = (hi − μ_old)/σ and φ the standard normal
  density: the two bound masses' P_old·log(P_old / P_new), plus the interior's
  Δ²/(2σ²)·(Φ(β) − Φ(α)) + (Δ/σ)·(φ(α) − φ(β)). It is never above the Gaussians' Δ²/(2σ²)
  (censoring is a function of the sample) and tends to it as the bounds recede.
"""

from __future__ import annotations

import math

import torch

# eq. 6's box: forward speed [0, 1] m/s, yaw rate [-1, 1] rad/s
LOW = (0.0, -1.0)
HIGH = (1.0, 1.0)
_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


def _bounds(like: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    return (torch.tensor(LOW, dtype=like.dtype, device=like.device),
            torch.tensor(HIGH, dtype=like.dtype, device=like.device))


def clip(action: torch.Tensor) -> torch.Tensor:
    """The executed action: `action` (B, 2) clipped to the box."""
    lo, hi = _bounds(action)
    return torch.maximum(torch.minimum(action, hi), lo)


def log_prob(mean: torch.Tensor, action: torch.Tensor, sigma: float) -> torch.Tensor:
    """(B,) log-likelihood of executed actions (B, 2), each in the box, under means (B, 2)."""
    lo, hi = _bounds(mean)
    inside = -0.5 * ((action - mean) / sigma) ** 2 - math.log(sigma) - _LOG_SQRT_2PI
    at_lo = torch.special.log_ndtr((lo - mean) / sigma)
    at_hi = torch.special.log_ndtr((mean - hi) / sigma)
    out = torch.where(action <= lo, at_lo, torch.where(action >= hi, at_hi, inside))
    return out.sum(dim=1)


def kl(mean_old: torch.Tensor, mean_new: torch.Tensor, sigma: float) -> torch.Tensor:
    """(B,) KL(π_old ‖ π_new) of the censored Gaussians with means (B, 2) and the same σ."""
    lo, hi = _bounds(mean_old)
    d = mean_old - mean_new
    a_old, b_old = (lo - mean_old) / sigma, (hi - mean_old) / sigma
    log_lo_old = torch.special.log_ndtr(a_old)
    log_hi_old = torch.special.log_ndtr(-b_old)
    log_lo_new = torch.special.log_ndtr((lo - mean_new) / sigma)
    log_hi_new = torch.special.log_ndtr((mean_new - hi) / sigma)
    p_in = torch.special.ndtr(b_old) - torch.special.ndtr(a_old)
    pdf_a = torch.exp(-0.5 * a_old**2 - _LOG_SQRT_2PI)
    pdf_b = torch.exp(-0.5 * b_old**2 - _LOG_SQRT_2PI)
    interior = d**2 / (2.0 * sigma**2) * p_in + d / sigma * (pdf_a - pdf_b)
    masses = (torch.exp(log_lo_old) * (log_lo_old - log_lo_new)
              + torch.exp(log_hi_old) * (log_hi_old - log_hi_new))
    return (interior + masses).sum(dim=1)
