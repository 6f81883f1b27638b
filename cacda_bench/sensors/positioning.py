"""Where each UAV believes it is: the paper's motion capture, or GNSS- / UWB-like noise.

Models (world ENU, horizontal and vertical alike):
- `mocap` (default; the paper's flights, §4.4): white noise N(0, 1 mm), sub-millimetre systems
  such as OptiTrack/Vicon;
- `uwb`: white noise N(0, 0.10 m), typical two-way-ranging UWB accuracy;
- `gnss`: a first-order Gauss-Markov bias (σ 0.5 m, τ 30 s) plus white noise N(0, 0.2 m),
  a standard-precision receiver without RTK.
Each UAV has its own noise stream, drawn from the generator passed in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from cacda_bench.errors import UserInputError


@dataclass(frozen=True)
class PositioningConfig:
    kind: str = "mocap"
    white_std: float | None = None  # m, overrides the kind's default
    bias_std: float | None = None  # m (gnss)
    bias_tau: float = 30.0  # s (gnss)

    def resolved(self) -> tuple[float, float]:
        defaults = {"mocap": (0.001, 0.0), "uwb": (0.10, 0.0), "gnss": (0.2, 0.5)}
        if self.kind not in defaults:
            raise UserInputError(f"positioning kind {self.kind!r}: choose one of {', '.join(defaults)}")
        w, b = defaults[self.kind]
        return (w if self.white_std is None else self.white_std,
                b if self.bias_std is None else self.bias_std)


class Positioning:
    def __init__(self, n: int, config: PositioningConfig | None = None):
        self.config = config or PositioningConfig()
        self.white, self.bias_std = self.config.resolved()
        self.n = n
        self.bias = np.zeros((n, 3))
        self._t = 0.0

    def reset(self, rng: np.random.Generator) -> None:
        shape = (self.n, 3)
        self.bias = rng.normal(0.0, self.bias_std, shape) if self.bias_std > 0 else np.zeros(shape)
        self._t = 0.0

    def measure(self, true_pos: np.ndarray, t: float, rng: np.random.Generator) -> np.ndarray:
        """(n, 3) measured positions at time t (s) from the true ones (n, 3)."""
        if self.bias_std > 0.0 and t > self._t:
            a = math.exp(-(t - self._t) / self.config.bias_tau)
            step = rng.normal(0.0, self.bias_std, self.bias.shape)
            self.bias = a * self.bias + math.sqrt(1.0 - a * a) * step
        self._t = t
        noise = rng.normal(0.0, self.white, true_pos.shape) if self.white > 0.0 else 0.0
        return true_pos + self.bias + noise
