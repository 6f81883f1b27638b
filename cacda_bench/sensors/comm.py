"""Nearest-neighbour communication (paper §3.3.1): each UAV broadcasts its measured position;
each receiver keeps the newest message from every other UAV and observes the nearest one's
relative position in its own body frame (x forward, y left), m.

Configurable range (messages from UAVs farther than `range_m` are not received), rate, latency
and drop probability. Defaults reproduce the paper: unlimited range, a broadcast every policy
period (10 Hz), no latency, no loss. With no message received the observation is (0, 0) and
`valid` is False.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from cacda_bench.errors import UserInputError


@dataclass(frozen=True)
class CommConfig:
    range_m: float = math.inf
    rate_hz: float = 10.0
    latency_s: float = 0.0
    drop_prob: float = 0.0

    def validate(self) -> None:
        if not self.range_m > 0:
            raise UserInputError(f"comm range_m must be > 0, got {self.range_m}")
        if not self.rate_hz > 0:
            raise UserInputError(f"comm rate_hz must be > 0, got {self.rate_hz}")
        if not self.latency_s >= 0:
            raise UserInputError(f"comm latency_s must be >= 0, got {self.latency_s}")
        if not 0.0 <= self.drop_prob <= 1.0:
            raise UserInputError(f"comm drop_prob must lie in [0, 1], got {self.drop_prob}")


class NeighborComm:
    def __init__(self, n: int, config: CommConfig | None = None):
        self.config = config or CommConfig()
        self.config.validate()
        self.n = n
        self.reset()

    def reset(self) -> None:
        self.latest = np.full((self.n, self.n, 2), np.nan)  # [receiver, sender] -> xy
        # broadcasts in flight, oldest first: (arrival time, received[receiver, sender], positions sent)
        self._queue: deque[tuple[float, np.ndarray, np.ndarray]] = deque()
        self.next_broadcast = 0.0
        self.sent = 0
        self.dropped = 0

    def broadcast(self, t: float, measured_xy: np.ndarray, true_xy: np.ndarray,
                  rng: np.random.Generator) -> None:
        """Every UAV sends its measured position (n, 2) at time t; range uses true positions. A message
        in range is lost with probability drop_prob, one draw of `rng` per such message in (sender,
        receiver) order."""
        cfg = self.config
        xy = np.asarray(true_xy, dtype=float)
        d = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])  # [sender, receiver]
        ok = ~np.eye(self.n, dtype=bool) & ~(d > cfg.range_m)
        if cfg.drop_prob > 0.0:
            draws = rng.random(int(ok.sum()))
            ok[ok] = ~(draws < cfg.drop_prob)
        self.sent += self.n * (self.n - 1)
        self.dropped += self.n * (self.n - 1) - int(ok.sum())
        self._queue.append((t + cfg.latency_s, ok.T.copy(), np.array(measured_xy, dtype=float)))
        self.next_broadcast = t + 1.0 / cfg.rate_hz

    def deliver(self, t: float) -> None:
        while self._queue and self._queue[0][0] <= t + 1e-12:
            _, received, xy = self._queue.popleft()
            self.latest[received] = np.broadcast_to(xy, self.latest.shape)[received]

    def observe(self, i: int, own_xy: np.ndarray, yaw: float) -> tuple[np.ndarray, bool]:
        """Nearest received neighbour of UAV i, body frame (x forward, y left), and validity."""
        rel = self.latest[i] - own_xy
        d = np.hypot(rel[:, 0], rel[:, 1])
        d[i] = np.nan
        if np.all(np.isnan(d)):
            return np.zeros(2), False
        j = int(np.nanargmin(d))
        c, s = math.cos(yaw), math.sin(yaw)
        x, y = rel[j]
        return np.array([c * x + s * y, -s * x + c * y]), True
