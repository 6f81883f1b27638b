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
- minibatches of 1024 within each epoch (Long et al.'s code uses 512-1024), each computed as
  micro-batches of 256 whose graphs join in one backward pass: the same loss and gradient as one
  1024-sample pass (tested), with conv1's activations in cache (an epoch takes ~0.75x the time);
- the likelihood (`Learner.likelihood`): "censored" (learner version 2's default) scores the
  action the simulator executed, the sample clipped to eq. 6's box (train/distribution.py);
  "gaussian" (version 1) scores the unclipped sample;
- the KL check (`Learner.kl_check`): "minibatch" (version 2) measures each minibatch's KL at the
  parameters about to step and stops before the first step beyond 4·KL_target (the full-batch KL
  of Algorithm 1 would need an extra pass over the batch per step; a minibatch of 1024 estimates
  it); β adapts on the KL of the stopping minibatch, or the mean of the last epoch's. "epoch"
  (version 1): the mean of an epoch's minibatch KLs, checked after the epoch, which let single
  epochs overshoot to 46 KL_target;
- β is kept in [BETA_MIN, BETA_MAX] = [0.01, 100] (version 2; version 1 reached 3.7e7);
- the actor's Adam moments (`Learner.actor_moments`): "warmup" (learner version 4) starts each update's
  maximization of L^PPO around its own π_old with zero moments and grows the step linearly from
  lr_θ/W to lr_θ over the update's first W minibatch steps (W: one epoch's, 8 with Table 2's T_max);
  "fresh" (version 3) starts from zero moments at the full step; "carry" (versions 1-2) kept them from
  the previous update. Carried moments made a stuck stage-2 update's first step move the policy 31
  KL_target (the previous update's last steps, dominated by β·KL's pull towards its π_old, set their
  momentum and scale), so the update stopped after it. Fresh moments cure that, but Adam's first step
  from zero moments is lr_θ·sign(g) on every weight whatever the gradient's size, so β cannot control
  it: 0.6-7.0 KL_target, and in 3 of 9 updates measured on the version-3 runs' batches the update
  stopped after that one step. The warm-up's first step is 1/W as large (KL ~1/W²: 0.01-0.11
  KL_target on the same batches, no update stopped) (experiments/retrain/README.md);
- π_old and V_old are the rollout's own means and values (the same weights);
- advantages normalized over the batch (Long et al.'s code does);
- the critic's target (line 19) is the discounted reward-to-go within the collected segment,
  bootstrapped with V(s_T) when the segment ends without a terminal state (the time cap or the
  end of the batch); arrival and collision are terminal.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from cacda_bench.errors import UserInputError
from cacda_bench.policies.network import ActorCritic
from cacda_bench.train import distribution

BETA_MIN, BETA_MAX = 0.01, 100.0  # β's range (learner version 2)
LIKELIHOODS = ("censored", "gaussian")
KL_CHECKS = ("minibatch", "epoch")
FIELDS = ("dense", "parked")
ACTOR_MOMENTS = ("warmup", "fresh", "carry")


@dataclass(frozen=True)
class Learner:
    """The learner's rules where version 1 had defects (the module docstring): `likelihood` of the
    executed or the unclipped action, `kl_check` per minibatch or per epoch, and `fields`: "dense", every
    UAV that arrives or collides flies again from its start once that is clear (Sim2DConfig.respawn),
    or "parked" (version 1's), it waits until its whole environment resets; `actor_moments`: "warmup",
    each update's actor steps start from zero Adam moments with the step grown to lr_θ over the first
    epoch, "fresh" (version 3), the same at the full step, or "carry" (versions 1-2). The defaults: what
    the learner probe chose by its rule (experiments/learner_probe/): the censored likelihood, the
    minibatch check, and parked fields (dense fields scored 4.4 standard errors below parked ones
    after 120,000 stage-2 samples); and fresh moments with the warm-up (version 4, the module docstring)."""

    likelihood: str = "censored"
    kl_check: str = "minibatch"
    fields: str = "parked"
    actor_moments: str = "warmup"

    def __post_init__(self) -> None:
        for name, value, allowed in (("likelihood", self.likelihood, LIKELIHOODS),
                                     ("kl-check", self.kl_check, KL_CHECKS),
                                     ("fields", self.fields, FIELDS),
                                     ("actor-moments", self.actor_moments, ACTOR_MOMENTS)):
            if value not in allowed:
                raise UserInputError(f"--{name} {value!r}: choose one of {', '.join(allowed)}")

    def log_prob(self, model: ActorCritic, mean: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """(B,) log-likelihood of the sampled actions (B, 2), unclipped as the rollout drew them."""
        if self.likelihood == "censored":
            return distribution.log_prob(mean, distribution.clip(action), model.sigma)
        return model.log_prob(mean, action)

    def kl(self, model: ActorCritic, mean_old: torch.Tensor, mean: torch.Tensor) -> torch.Tensor:
        """(B,) KL(π_old ‖ π) of the distributions that `log_prob` scores."""
        if self.likelihood == "censored":
            return distribution.kl(mean_old, mean, model.sigma)
        return model.kl(mean_old, mean)


@dataclass(frozen=True)
class PPOConfig:
    """Table 2, plus our minibatch and precision choices (T_max, GAE's lambda and the critic's step are a
    stage's settings: train/settings.py)."""

    gamma: float = 0.99
    epochs_pi: int = 20
    epochs_v: int = 10
    beta0: float = 1.0
    kl_target: float = 15e-4
    xi: float = 50.0
    lr_pi: float = 5e-5
    beta_high: float = 2.0
    beta_low: float = 0.5
    alpha: float = 1.5
    minibatch: int = 1024
    # each minibatch's passes run as micro-batches of this size (the same loss and gradient)
    micro_batch: int = 256
    # autocast the update's passes to bfloat16; off by default (exact float32 everywhere): a CPU without
    # bfloat16 instructions emulates them, 14x slower than float32 for a 400-sample update on an AVX2
    # EPYC. The CLI's --precision auto turns it on where fast_bf16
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
    mean_old: torch.Tensor  # (B, 2) the rollout's means (π_old)
    v_old: torch.Tensor  # (B,) the rollout's values (the critic that made the advantages)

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


def adapt_beta(kl: float, beta: float, cfg: PPOConfig, bounded: bool = True) -> float:
    """Lines 22-27, kept in [BETA_MIN, BETA_MAX] where `bounded` (learner version 2)."""
    if kl > cfg.beta_high * cfg.kl_target:
        beta = cfg.alpha * beta
    elif kl < cfg.beta_low * cfg.kl_target:
        beta = beta / cfg.alpha
    return min(max(beta, BETA_MIN), BETA_MAX) if bounded else beta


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


def _micro(model_pass: Callable[[torch.Tensor], torch.Tensor], idx: torch.Tensor,
           micro: int) -> torch.Tensor:
    """`model_pass` over idx in slices of `micro`, joined: one graph, as one pass over idx computes."""
    if len(idx) <= micro:
        return model_pass(idx)
    return torch.cat([model_pass(idx[k:k + micro]) for k in range(0, len(idx), micro)])


def fit_critic(model: ActorCritic, opt_v: torch.optim.Optimizer, batch: Batch, epochs: int, minibatch: int,
               gen: torch.Generator, bf16: bool = False, device: str = "cpu",
               micro: int = 256) -> tuple[float, float]:
    """Lines 18-20: `epochs` passes of Adam on (reward-to-go − V)² in shuffled minibatches. Returns the
    mean minibatch loss of the first and of the last epoch (0, 0 for no epochs)."""
    n = len(batch)
    means: list[float] = []

    def value(idx: torch.Tensor) -> torch.Tensor:
        with _autocast(bf16, device):
            return model.value(*batch.take(idx)).float()

    for _ in range(epochs):
        perm = torch.randperm(n, generator=gen)
        losses = []
        for i in range(0, n, minibatch):
            idx = perm[i:i + minibatch]
            v = _micro(value, idx, micro)
            loss = ((batch.ret[idx] - v) ** 2).mean()
            opt_v.zero_grad(set_to_none=True)
            loss.backward()
            opt_v.step()
            losses.append(float(loss.detach()))
        means.append(float(np.mean(losses)))
    return (means[0], means[-1]) if means else (0.0, 0.0)


def _scale_lr(opt: torch.optim.Optimizer, base: list[float], factor: float) -> None:
    """Each parameter group's step size set to `factor` times its `base`."""
    for g, lr in zip(opt.param_groups, base, strict=True):
        g["lr"] = lr * factor


def update(model: ActorCritic, opt_pi: torch.optim.Optimizer, opt_v: torch.optim.Optimizer,
           batch: Batch, beta: float, cfg: PPOConfig, gen: torch.Generator,
           device: str = "cpu", learner: Learner | None = None) -> dict[str, float]:
    """Lines 10-27 of Algorithm 1 under `learner`'s rules (None: version 2's). Returns statistics
    including the new β, the largest minibatch KL / KL_target and whether the KL check stopped."""
    learner = learner or Learner()
    n = len(batch)
    adv = normalized_advantages(batch)
    bf16 = cfg.bf16 and device in ("cpu", "cuda")
    mean_old = batch.mean_old
    with torch.no_grad():
        logp_old = learner.log_prob(model, mean_old, batch.action)

    def actor_mean(idx: torch.Tensor) -> torch.Tensor:
        with _autocast(bf16, device):
            return model.mean(*batch.take(idx)).float()

    per_minibatch = learner.kl_check == "minibatch"
    if learner.actor_moments in ("fresh", "warmup"):
        opt_pi.state.clear()  # the optimizer starts each moment at zero (and its step count at 0)
    warmup = -(-n // cfg.minibatch) if learner.actor_moments == "warmup" else 0  # one epoch's steps
    lr_pi = [g["lr"] for g in opt_pi.param_groups]
    kl = 0.0
    kl_max = 0.0
    epochs_run = 0
    steps = 0
    stopped = False
    pi_loss = 0.0
    for _ in range(cfg.epochs_pi):
        perm = torch.randperm(n, generator=gen)
        kls = []
        for i in range(0, n, cfg.minibatch):
            idx = perm[i:i + cfg.minibatch]
            mean = _micro(actor_mean, idx, cfg.micro_batch)
            logp = learner.log_prob(model, mean, batch.action[idx])
            ratio = torch.exp(logp - logp_old[idx])
            kl_mb = learner.kl(model, mean_old[idx], mean).mean()
            kl_now = float(kl_mb.detach())
            kl_max = max(kl_max, kl_now)
            if per_minibatch and kl_now > 4.0 * cfg.kl_target:
                kl, stopped = kl_now, True  # before this step
                break
            loss = kl_penalty_loss(ratio, adv[idx], kl_mb, beta, cfg.xi, cfg.kl_target)
            opt_pi.zero_grad(set_to_none=True)
            loss.backward()
            if steps < warmup:  # the step grows linearly to lr_θ over the first epoch
                _scale_lr(opt_pi, lr_pi, (steps + 1) / warmup)
            opt_pi.step()
            steps += 1
            kls.append(kl_now)
            pi_loss = float(loss.detach())
        if stopped:
            break
        kl = float(np.mean(kls))
        epochs_run += 1
        if not per_minibatch and kl > 4.0 * cfg.kl_target:
            stopped = True
            break
    _scale_lr(opt_pi, lr_pi, 1.0)
    v_first, v_loss = fit_critic(model, opt_v, batch, cfg.epochs_v, cfg.minibatch, gen, bf16, device,
                                 cfg.micro_batch)
    new_beta = adapt_beta(kl, beta, cfg, bounded=per_minibatch)
    return {"kl": kl, "beta": new_beta, "epochs_pi": float(epochs_run), "pi_steps": float(steps),
            "kl_max_ratio": kl_max / cfg.kl_target, "kl_stopped": float(stopped), "pi_loss": pi_loss,
            "v_loss": v_loss, "v_loss_first_epoch": v_first,
            "v_explained_variance": explained_variance(batch.v_old, batch.ret)}
