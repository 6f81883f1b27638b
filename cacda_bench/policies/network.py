"""The actor-critic of §3.4 and its stage-1 partial form.

Full network (each of actor and critic, separate towers as in Long et al.'s code):
    lidar (3, 512) -> conv1d 32 k5 s2 p1 -> ReLU -> conv1d 32 k3 s2 p1 -> ReLU -> flatten (4096)
    -> FC 256 -> ReLU; concat [that, goal (2), neighbor (2), velocity (2)] -> FC 128 -> ReLU
    -> actor: [sigmoid(vx), tanh(wz)] means; critic: one linear value.
Partial network (CRL stage 1, no LiDAR branch): [goal, neighbor, velocity] -> FC 128 -> ReLU ->
the same heads. Expansion (`expand_partial`): the full network's FC 128 takes the partial one's
weights for its six non-LiDAR inputs and its bias; its 256 LiDAR columns start at zero, so the
expanded network computes exactly what the partial one did, and the LiDAR branch (conv, FC 256)
starts from its usual random initialization and enters through the gradient. The heads are copied.

Exploration: a Gaussian with a set (not learned) σ = 0.3 on both actions (the paper's "set
sigma"; 0.3 is what training_notes.md measured as workable for v in [0, 1]); the log-probability is
of the unclipped sample, the environment receives the clipped one.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from cacda_bench.task.observation import LIDAR_BEAMS, LIDAR_FRAMES, LIDAR_RANGE

ARCH_VERSION = 2
LOW_DIM = 6  # goal (2), neighbor (2), velocity (2)
# Input scales of [goal, neighbor, velocity] (ours; the paper is silent and Long et al. feed raw
# values with goals <= 10 m away). Table 3's goals are 33 m away: raw, they put a fresh network's
# pre-activations at about -5 (v = sigmoid -> 0.005) and +2..3.5 (w = tanh -> ±1), so both heads
# start saturated and their gradients vanish (measured on stage 1's start, version 1). Goal in
# units of 10 m, neighbour in units of d_e = 5 m, velocity as is.
LOW_SCALE = (10.0, 10.0, 5.0, 5.0, 1.0, 1.0)


def lidar_features_dim() -> int:
    n = (LIDAR_BEAMS + 2 * 1 - 5) // 2 + 1
    n = (n + 2 * 1 - 3) // 2 + 1
    return 32 * n


class Tower(nn.Module):
    """One tower (actor body or critic body) with `out` outputs."""

    def __init__(self, out: int, lidar: bool):
        super().__init__()
        self.lidar = lidar
        if lidar:
            self.conv1 = nn.Conv1d(LIDAR_FRAMES, 32, kernel_size=5, stride=2, padding=1)
            self.conv2 = nn.Conv1d(32, 32, kernel_size=3, stride=2, padding=1)
            self.fc_lidar = nn.Linear(lidar_features_dim(), 256)
        self.fc = nn.Linear((256 if lidar else 0) + LOW_DIM, 128)
        self.head = nn.Linear(128, out)
        self.low_scale: torch.Tensor
        self.register_buffer("low_scale", torch.tensor(LOW_SCALE), persistent=False)

    def forward(self, lidar: torch.Tensor | None, low: torch.Tensor) -> torch.Tensor:
        low = low / self.low_scale
        if self.lidar:
            assert lidar is not None
            x = lidar / LIDAR_RANGE - 0.5  # Long et al.'s normalization to [-0.5, 0.5]
            x = torch.relu(self.conv1(x))
            x = torch.relu(self.conv2(x))
            x = torch.relu(self.fc_lidar(x.flatten(1)))
            low = torch.cat([x, low], dim=1)
        return self.head(torch.relu(self.fc(low)))


class ActorCritic(nn.Module):
    def __init__(self, lidar: bool = True, sigma: float = 0.3):
        super().__init__()
        self.has_lidar = lidar
        self.sigma = sigma
        self.actor = Tower(2, lidar)
        self.critic = Tower(1, lidar)

    def describe(self) -> dict[str, object]:
        return {"arch_version": ARCH_VERSION, "lidar": self.has_lidar, "sigma": self.sigma}

    def mean(self, lidar: torch.Tensor | None, low: torch.Tensor) -> torch.Tensor:
        out = self.actor(lidar, low)
        return torch.stack([torch.sigmoid(out[:, 0]), torch.tanh(out[:, 1])], dim=1)

    def value(self, lidar: torch.Tensor | None, low: torch.Tensor) -> torch.Tensor:
        return self.critic(lidar, low)[:, 0]

    def log_prob(self, mean: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        var = self.sigma ** 2
        return (-((action - mean) ** 2) / (2 * var) - math.log(self.sigma)
                - 0.5 * math.log(2 * math.pi)).sum(dim=1)

    def kl(self, mean_old: torch.Tensor, mean_new: torch.Tensor) -> torch.Tensor:
        """KL(π_old ‖ π_new) per sample for Gaussians with the same set σ."""
        return ((mean_old - mean_new) ** 2).sum(dim=1) / (2 * self.sigma ** 2)


def expand_partial(partial: ActorCritic) -> ActorCritic:
    """A full network computing exactly what `partial` computes (see the module docstring)."""
    if partial.has_lidar:
        raise ValueError("expand_partial needs a partial (no-LiDAR) network")
    full = ActorCritic(lidar=True, sigma=partial.sigma)
    with torch.no_grad():
        for tp, tf in ((partial.actor, full.actor), (partial.critic, full.critic)):
            tf.fc.weight.zero_()
            tf.fc.weight[:, 256:] = tp.fc.weight
            tf.fc.bias.copy_(tp.fc.bias)
            tf.head.load_state_dict(tp.head.state_dict())
    return full
