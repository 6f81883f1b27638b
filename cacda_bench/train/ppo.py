"""PPO as the paper's Algorithm 1 (Table 2), with the choices the paper leaves open.

Per iteration: collect >= T_max samples with the current policy (all UAVs of all environments:
centralized training, decentralized execution); GAE (λ, γ); π_old ← π; up to E_π actor epochs
maximizing  Σ ρ·Â − β·KL(π_old‖π) − ξ·max(0, KL − 2·KL_target)²  (Adam, lr_θ), stopping when
KL > 4·KL_target; E_v critic epochs on (reward-to-go − V)² (Adam, lr_φ); then β ← α·β if
KL > β_high·KL_target, β ← β/α if KL < β_low·KL_target.
Reported beside the losses: the explained variance of the batch's reward-to-go by the critic as
it was when it made the batch's advantages (before its epochs on this batch).

Our choices where the paper is silent (saved in every run's config):
- the ξ term is subtracted (a penalty): the printed "+" would reward leaving the trust region;
- minibatches of 1024 within each epoch (Long et al.'s code uses 512-1024); the KL that
  drives the early stop and β is the mean over the epoch's minibatches, measured before each
  minibatch's step, so no extra pass over the batch is needed;
- advantages normalized over the batch (Long et al.'s code does);
- the critic's target (line 19) is the discounted reward-to-go within the collected segment,
  bootstrapped with V(s_T) when the segment ends without a terminal state (the time cap or the
  end of the batch); arrival and collision are terminal.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from cacda_bench.policies.network import ActorCritic


@dataclass(frozen=True)
class PPOConfig:
    """Table 2, plus our minibatch and precision choices."""

    lam: float = 0.95
    gamma: float = 0.99
    t_max: int = 8000
    epochs_pi: int = 20
    epochs_v: int = 10
    beta0: float = 1.0
    kl_target: float = 15e-4
    xi: float = 50.0
    lr_pi: float = 5e-5
    lr_v: float = 1e-3
    beta_high: float = 2.0
    beta_low: float = 0.5
    alpha: float = 1.5
    minibatch: int = 1024
    # autocast the update's passes to bfloat16; off by default (exact float32 everywhere): a CPU without
    # bfloat16 instructions emulates them, 14x slower than float32 for a 400-sample update on an AVX2
    # EPYC (session 32). The CLI's --precision auto turns it on where fast_bf16
    bf16: bool = False


def gae(rewards: np.ndarray, values: np.ndarray, next_values: np.ndarray, terminal: np.ndarray,
        cut: np.ndarray, gamma: float, lam: float) -> tuple[np.ndarray, np.ndarray]:
    """Advantages and reward-to-go targets, vectorized over agents.

    All arrays (T, M) for M agent slots; `next_values[t]` is V(s_{t+1}) for that slot;
    `terminal` ends an episode (no bootstrap); `cut` ends a segment that is bootstrapped with
    next_values (time cap, end of batch, or the slot idle afterwards). Slots that did not act
    at t must have cut = True and reward 0 (their outputs are ignored).
    Returns (advantages, returns-to-go), both (T, M)."""
    T = rewards.shape[0]
    adv = np.zeros_like(rewards)
    ret = np.zeros_like(rewards)
    a_next = np.zeros(rewards.shape[1])
    g_next = np.zeros(rewards.shape[1])
    for t in range(T - 1, -1, -1):
        cont = ~(terminal[t] | cut[t])
        boot = np.where(terminal[t], 0.0, next_values[t])
        delta = rewards[t] + gamma * boot - values[t]
        a_next = delta + gamma * lam * np.where(cont, a_next, 0.0)
        g_next = rewards[t] + gamma * np.where(cont, g_next, boot)
        adv[t] = a_next
        ret[t] = g_next
    return adv, ret


@dataclass
class Batch:
    lidar: torch.Tensor | None  # (B, 3, 512)
    low: torch.Tensor  # (B, 6)
    action: torch.Tensor  # (B, 2) unclipped samples
    adv: torch.Tensor  # (B,)
    ret: torch.Tensor  # (B,)

    def __len__(self) -> int:
        return int(self.low.shape[0])

    def take(self, idx: torch.Tensor) -> tuple[torch.Tensor | None, torch.Tensor]:
        return (None if self.lidar is None else self.lidar[idx]), self.low[idx]


def normalized_advantages(batch: Batch) -> torch.Tensor:
    """The batch's advantages normalized over the batch, as every update uses them."""
    return (batch.adv - batch.adv.mean()) / (batch.adv.std() + 1e-8)


def kl_penalty_loss(ratio: torch.Tensor, adv: torch.Tensor, kl: torch.Tensor, beta: float,
                    xi: float, kl_target: float) -> torch.Tensor:
    """−L^PPO of line 12: −(mean ρ·Â − β·KL − ξ·max(0, KL − 2·KL_target)²)."""
    return -(ratio * adv).mean() + beta * kl + xi * torch.clamp(kl - 2.0 * kl_target, min=0.0) ** 2


def explained_variance(pred: torch.Tensor, target: torch.Tensor) -> float:
    """1 − Var(target − pred) / Var(target): the share of the returns' variance the critic's values
    account for (1 exact, 0 no better than the batch's mean, below 0 worse); NaN where the returns
    do not vary."""
    var = float(target.var())
    return float("nan") if var == 0.0 else 1.0 - float((target - pred).var()) / var


def adapt_beta(kl: float, beta: float, cfg: PPOConfig) -> float:
    """Lines 22-27."""
    if kl > cfg.beta_high * cfg.kl_target:
        return cfg.alpha * beta
    if kl < cfg.beta_low * cfg.kl_target:
        return beta / cfg.alpha
    return beta


def fast_bf16(device: str) -> bool:
    """Whether bfloat16 passes are faster than float32 here: on CUDA, and on CPUs with bfloat16
    instructions (AVX512-BF16 or AMX); elsewhere oneDNN emulates them, 1.8x slower than float32
    for this network (measured on an AVX-512 Xeon without them)."""
    if device.startswith("cuda"):
        return True
    try:
        flags = Path("/proc/cpuinfo").read_text()
    except OSError:
        return False
    return "avx512_bf16" in flags or "amx_bf16" in flags


def _autocast(enabled: bool, device: str) -> torch.autocast:
    return torch.autocast(device_type=device, dtype=torch.bfloat16, enabled=enabled)


def fit_critic(model: ActorCritic, opt_v: torch.optim.Optimizer, batch: Batch, epochs: int, minibatch: int,
               gen: torch.Generator, bf16: bool = False, device: str = "cpu") -> tuple[float, float]:
    """Lines 18-20: `epochs` passes of Adam on (reward-to-go − V)² in shuffled minibatches. Returns the
    mean minibatch loss of the first and of the last epoch (0, 0 for no epochs)."""
    n = len(batch)
    means: list[float] = []
    for _ in range(epochs):
        perm = torch.randperm(n, generator=gen)
        losses = []
        for i in range(0, n, minibatch):
            idx = perm[i:i + minibatch]
            with _autocast(bf16, device):
                v = model.value(*batch.take(idx)).float()
            loss = ((batch.ret[idx] - v) ** 2).mean()
            opt_v.zero_grad(set_to_none=True)
            loss.backward()
            opt_v.step()
            losses.append(float(loss.detach()))
        means.append(float(np.mean(losses)))
    return (means[0], means[-1]) if means else (0.0, 0.0)


def update(model: ActorCritic, opt_pi: torch.optim.Optimizer, opt_v: torch.optim.Optimizer,
           batch: Batch, beta: float, cfg: PPOConfig, gen: torch.Generator,
           device: str = "cpu") -> dict[str, float]:
    """Lines 10-27 of Algorithm 1. Returns statistics including the new β."""
    n = len(batch)
    adv = normalized_advantages(batch)
    bf16 = cfg.bf16 and device in ("cpu", "cuda")
    chunks = [torch.arange(i, min(i + 4096, n)) for i in range(0, n, 4096)]
    with torch.no_grad(), _autocast(bf16, device):
        mean_old = torch.cat([model.mean(*batch.take(idx)) for idx in chunks]).float()
        # the critic that made this batch's advantages, before it fits the batch's returns
        v_old = torch.cat([model.value(*batch.take(idx)) for idx in chunks]).float()
    logp_old = model.log_prob(mean_old, batch.action)
    kl = 0.0
    epochs_run = 0
    pi_loss = 0.0
    for _ in range(cfg.epochs_pi):
        perm = torch.randperm(n, generator=gen)
        kls = []
        for i in range(0, n, cfg.minibatch):
            idx = perm[i:i + cfg.minibatch]
            with _autocast(bf16, device):
                mean = model.mean(*batch.take(idx)).float()
            logp = model.log_prob(mean, batch.action[idx])
            ratio = torch.exp(logp - logp_old[idx])
            kl_mb = model.kl(mean_old[idx], mean).mean()
            loss = kl_penalty_loss(ratio, adv[idx], kl_mb, beta, cfg.xi, cfg.kl_target)
            opt_pi.zero_grad(set_to_none=True)
            loss.backward()
            opt_pi.step()
            kls.append(float(kl_mb.detach()))
            pi_loss = float(loss.detach())
        kl = float(np.mean(kls))
        epochs_run += 1
        if kl > 4.0 * cfg.kl_target:
            break
    v_first, v_loss = fit_critic(model, opt_v, batch, cfg.epochs_v, cfg.minibatch, gen, bf16, device)
    new_beta = adapt_beta(kl, beta, cfg)
    return {"kl": kl, "beta": new_beta, "epochs_pi": float(epochs_run), "pi_loss": pi_loss,
            "v_loss": v_loss, "v_loss_first_epoch": v_first,
            "v_explained_variance": explained_variance(v_old, batch.ret)}
