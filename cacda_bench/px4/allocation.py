"""control_allocator (PX4 v1.14): rotor effectiveness, normalized pseudo-inverse, sequential
desaturation with airmode disabled; motor outputs u in [0, 1].

Control vector c = [τx, τy, τz, Tx, Ty, Tz], normalized, FRD body frame (Tz < 0 is up).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from cacda_bench.px4.params import Px4Params

MINIMUM_YAW_MARGIN = 0.15  # ControlAllocationSequentialDesaturation.hpp
_AXIS = np.array([0.0, 0.0, -1.0])  # rotor thrust axis, FRD (ActuatorEffectivenessRotors)


def rotor_effectiveness(positions_frd: np.ndarray, ct: np.ndarray, km: np.ndarray) -> np.ndarray:
    """(6, n) effectiveness E: column i = [CT·(r_i × a) − CT·KM·a, CT·a] with a = (0, 0, −1)."""
    n = positions_frd.shape[0]
    E = np.zeros((6, n))
    for i in range(n):
        E[0:3, i] = ct[i] * np.cross(positions_frd[i], _AXIS) - ct[i] * km[i] * _AXIS
        E[3:6, i] = ct[i] * _AXIS
    return E


@dataclass(frozen=True)
class Allocation:
    """The normalized mix: u = mix @ c; `scale` maps physical to normalized control."""

    mix: np.ndarray  # (n, 6)
    effectiveness: np.ndarray  # (6, n), un-normalized
    scale: np.ndarray  # (6,)

    @property
    def allocated_matrix(self) -> np.ndarray:
        """(6, n): normalized control actually delivered by u, (E·u) ∘ scale."""
        return self.effectiveness * self.scale[:, None]


def normalized_pseudo_inverse(E: np.ndarray) -> Allocation:
    """ControlAllocationPseudoInverse with normalize_rpy (multirotor)."""
    mix = np.linalg.pinv(E)  # (n, 6)
    n = mix.shape[0]
    scale = np.ones(6)
    n_roll = int(np.sum(np.abs(mix[:, 0]) > 1e-3))
    n_pitch = int(np.sum(np.abs(mix[:, 1]) > 1e-3))
    roll_s = np.sqrt(np.sum(mix[:, 0] ** 2) / (n_roll / 2.0)) if n_roll else 1.0
    pitch_s = np.sqrt(np.sum(mix[:, 1] ** 2) / (n_pitch / 2.0)) if n_pitch else 1.0
    scale[0] = scale[1] = max(roll_s, pitch_s)
    scale[2] = float(np.max(mix[:, 2]))
    scale[5] = 1.0
    for axis in (2, 1, 0):
        col = np.abs(mix[:, 3 + axis])
        nz = int(np.sum(col > 1.1920929e-07))
        scale[3 + axis] = float(np.sum(col) / nz) if nz else scale[5]
    mix = mix / scale[None, :]
    mix[np.abs(mix) < 1e-3] = 0.0
    assert mix.shape == (n, 6)
    return Allocation(mix=mix, effectiveness=E, scale=scale)


def allocation_from_params(params: Px4Params) -> Allocation:
    """The mix of the airframe described by CA_ROTOR_COUNT and CA_ROTORi_{PX,PY,PZ,CT,KM}."""
    n = int(params["CA_ROTOR_COUNT"])
    pos = np.array([[params[f"CA_ROTOR{i}_P{a}"] for a in "XYZ"] for i in range(n)])
    ct = np.array([params[f"CA_ROTOR{i}_CT"] for i in range(n)])
    km = np.array([params[f"CA_ROTOR{i}_KM"] for i in range(n)])
    return normalized_pseudo_inverse(rotor_effectiveness(pos, ct, km))


@njit(cache=True)
def _desat_gain(vec: np.ndarray, u: np.ndarray, umin: float, umax: float) -> float:
    k_min = 0.0
    k_max = 0.0
    for i in range(u.shape[0]):
        if abs(vec[i]) < 0.2:  # weak actuators would need huge gains
            continue
        if u[i] < umin:
            k = (umin - u[i]) / vec[i]
            k_min = min(k_min, k)
            k_max = max(k_max, k)
        if u[i] > umax:
            k = (umax - u[i]) / vec[i]
            k_min = min(k_min, k)
            k_max = max(k_max, k)
    return k_min + k_max


@njit(cache=True)
def _desaturate(u: np.ndarray, vec: np.ndarray, umin: float, umax: float,
                allow_increase: bool) -> None:
    """desaturateActuators: a full step, then a half step, along `vec`."""
    gain = _desat_gain(vec, u, umin, umax)
    if gain < 0.0 and not allow_increase:
        return
    for i in range(u.shape[0]):
        u[i] += gain * vec[i]
    gain = 0.5 * _desat_gain(vec, u, umin, umax)
    for i in range(u.shape[0]):
        u[i] += gain * vec[i]


@njit(cache=True)
def allocate(mix: np.ndarray, allocated: np.ndarray, c: np.ndarray, u: np.ndarray,
             unallocated: np.ndarray) -> None:
    """Sequential desaturation, airmode disabled (mixAirmodeDisabled + mixYaw), then clip.

    mix (n, 6), allocated (6, n), c (6,) normalized control; writes u (n,) in [0, 1] and the
    torque that could not be delivered, `unallocated` (3,) = c[0:3] − delivered.
    """
    n = u.shape[0]
    thrust_z = mix[:, 5].copy()
    roll = mix[:, 0].copy()
    pitch = mix[:, 1].copy()
    yaw = mix[:, 2].copy()
    for i in range(n):
        u[i] = (mix[i, 0] * c[0] + mix[i, 1] * c[1] + mix[i, 3] * c[3] + mix[i, 4] * c[4]
                + mix[i, 5] * c[5])
    _desaturate(u, thrust_z, 0.0, 1.0, False)  # thrust: reduce only
    _desaturate(u, roll, 0.0, 1.0, True)
    _desaturate(u, pitch, 0.0, 1.0, True)
    for i in range(n):
        u[i] += yaw[i] * c[2]
    _desaturate(u, yaw, 0.0, 1.0 + MINIMUM_YAW_MARGIN, True)
    _desaturate(u, thrust_z, 0.0, 1.0, False)
    for i in range(n):
        u[i] = min(max(u[i], 0.0), 1.0)
    for a in range(3):
        delivered = 0.0
        for i in range(n):
            delivered += allocated[a, i] * u[i]
        unallocated[a] = c[a] - delivered
