"""The Hokuyo UST-05LX ring (assets/ust05lx): 1025 rangefinder beams over 270°, 5 m range.

The ring is built from MuJoCo rangefinder sensors, but MuJoCo evaluates sensors at every physics
step, which for 6 x 1025 beams costs ~14x the physics. So the world compiles with sensors disabled
and the ring is evaluated only when a scan is due, by a compiled caster (`sensors/raycast.py`:
MuJoCo's ray rules, culled per scan by the ring's geometry) along the same rays the rangefinders
cast (from the ring's origin along the 1025 site z axes, excluding the carrying body); tests check
the values agree with the rangefinders in every scene and at hard poses. MuJoCo's batched
`mj_multiRay` is kept beside it as `raw_multiray` (about 7x slower here).

Readings: the distance to the first hit; a beam that hits nothing within `max_range` reads
`max_range` (MuJoCo's rangefinder reads −1); Gaussian range noise N(0, σ) on hits (datasheet
accuracy ±40 mm, taken as 2σ: σ = 20 mm), clipped to [0, max_range].

Down-sampling 1025 -> 512 (paper §3.3.1): decimation, beams 0, 2, ..., 1022 (the last beam,
+135°, is dropped), so the 512 policy beams are exact raw beams at −135° + k·(270/512)°·... no
interpolation: the 2-D trainer casts exactly these 512 directions.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cache

import mujoco
import numpy as np
from numba import njit

from cacda_bench.model.builder import lidar_spec, uav_prefix
from cacda_bench.model.vehicle import VehicleAsset
from cacda_bench.sensors.raycast import RingCaster

RAW_BEAMS = 1025
POLICY_BEAMS = 512
FOV_DEG = 270.0
DECIMATION = np.arange(0, 2 * POLICY_BEAMS, 2)  # raw beam indices kept for the policy


def beam_angles(n: int = RAW_BEAMS) -> np.ndarray:
    """(n,) rad, sensor frame: beam k at −135° + k·270°/(RAW_BEAMS − 1), counter-clockwise."""
    step = np.radians(FOV_DEG) / (RAW_BEAMS - 1)
    return -np.radians(FOV_DEG / 2.0) + step * np.arange(RAW_BEAMS)[:n]


def policy_beam_angles() -> np.ndarray:
    """(512,) rad: the directions of the down-sampled frame."""
    return beam_angles()[DECIMATION]


@dataclass(frozen=True)
class LidarConfig:
    max_range: float = 5.0  # m, UST-05LX
    noise_std: float = 0.02  # m, ±40 mm accuracy as 2σ
    scan_period: float = 0.025  # s, UST-05LX (40 Hz)


@cache
def ring_directions() -> np.ndarray:
    """(1025, 3) unit beam directions in the ring's own frame, read from the ring asset."""
    spec = lidar_spec(rangefinders=False)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    b = m.body("lidar").id
    R = d.xmat[b].reshape(3, 3)
    s0 = m.site("beam_0000").id
    return np.ascontiguousarray(d.site_xmat[s0:s0 + RAW_BEAMS].reshape(RAW_BEAMS, 3, 3)[:, :, 2] @ R)


class Lidar:
    """Scans of every UAV's ring in a compiled world (`Sim.model` / `Sim.data`).

    The rays: from the vehicle's `lidar_mount` site along the ring asset's beam directions, in
    the frame of the carrying body (the vehicle is one fused body), which is excluded."""

    def __init__(self, model: mujoco.MjModel, vehicle: VehicleAsset, n_uavs: int,
                 config: LidarConfig | None = None):
        self.model = model
        self.config = config or LidarConfig()
        self.n = n_uavs
        self.body = np.array([model.body(uav_prefix(i) + "base_link").id for i in range(n_uavs)],
                             dtype=np.int64)
        vspec = vehicle.spec()
        mount = vspec.site("lidar_mount")
        Rm = np.empty(9)
        mujoco.mju_quat2Mat(Rm, np.asarray(mount.quat, dtype=float))
        self._dirs_body = np.ascontiguousarray(ring_directions() @ Rm.reshape(3, 3).T)
        self._origin_body = np.asarray(mount.pos, dtype=float)
        self._geomid = np.zeros(RAW_BEAMS, dtype=np.int32)
        self._dist = np.zeros(RAW_BEAMS)
        self._caster = RingCaster(model)
        self._layouts: list[tuple[np.ndarray | None, tuple[np.ndarray, float, float, bool]]] = []

    @property
    def mount(self) -> np.ndarray:
        """(3,) the ring's origin in the UAV's body frame (FLU), m."""
        return self._origin_body

    def _beam_layout(self, beams: np.ndarray | None) -> tuple[np.ndarray, float, float, bool]:
        """The beams' body-frame directions, and their first angle and spacing when they lie at
        uniform angles in the body's xy plane (the caster's culling needs that)."""
        dirs = self._dirs_body if beams is None else np.ascontiguousarray(self._dirs_body[beams])
        ang = np.arctan2(dirs[:, 1], dirs[:, 0])
        step = float(ang[1] - ang[0]) if len(ang) > 1 else 1.0
        planar = bool(np.all(np.abs(dirs[:, 2]) < 1e-12) and len(ang) > 1 and step > 0 and
                      np.allclose(ang, ang[0] + step * np.arange(len(ang)), atol=1e-12, rtol=0))
        return dirs, float(ang[0]), step, planar

    def raw(self, data: mujoco.MjData, beams: np.ndarray | None = None) -> np.ndarray:
        """(n, len(beams)) distances (m; −1 for no hit within max range), noiseless, at the poses
        in `data` (run `mj_kinematics` first if qpos changed since the last forward pass), by the
        compiled caster (`sensors/raycast.py`): the rangefinders' values."""
        layout = None
        for ref, lay in self._layouts:
            if ref is beams or (ref is not None and beams is not None and np.array_equal(ref, beams)):
                layout = lay
                break
        if layout is None:
            layout = self._beam_layout(beams)
            self._layouts.append((beams, layout))
        dirs, theta0, step, planar = layout
        out = np.empty((self.n, len(dirs)))
        self._caster.cast_all(data, self.body, self._origin_body, dirs, theta0, step, planar,
                              self.config.max_range, out)
        return out

    def raw_multiray(self, data: mujoco.MjData, beams: np.ndarray | None = None) -> np.ndarray:
        """`raw` through MuJoCo's batched `mj_multiRay` (the same rays; a reference and a
        benchmark baseline). A hit just past max range may survive its geom culling."""
        k = RAW_BEAMS if beams is None else len(beams)
        dirs = self._dirs_body if beams is None else self._dirs_body[beams]
        out = np.empty((self.n, k))
        m = self.model
        for i in range(self.n):
            b = self.body[i]
            R = data.xmat[b].reshape(3, 3)
            vec = (dirs @ R.T).ravel()
            origin = data.xpos[b] + R @ self._origin_body
            mujoco.mj_multiRay(m, data, origin, vec, None, 1, int(b), self._geomid[:k],
                               self._dist[:k], None, k, self.config.max_range)
            out[i] = self._dist[:k]
        return out

    def rangefinders(self, data: mujoco.MjData) -> np.ndarray:
        """(n, 1025): the rangefinder sensors themselves, in a world built with
        `rangefinders=True` (slow; the reference for tests)."""
        m = self.model
        sensor0 = [m.sensor(uav_prefix(i) + "range_0000").id for i in range(self.n)]
        flags = int(m.opt.disableflags)
        m.opt.disableflags = flags & ~int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
        try:
            mujoco.mj_forward(m, data)
        finally:
            m.opt.disableflags = flags
        out = np.empty((self.n, RAW_BEAMS))
        for i in range(self.n):
            a = m.sensor_adr[sensor0[i]]
            out[i] = data.sensordata[a:a + RAW_BEAMS]
        return out

    def readings(self, raw: np.ndarray, key: tuple[int, int] | None,
                 beams: np.ndarray | None = None) -> np.ndarray:
        """Raw distances -> readings (float32): misses and hits beyond range read max range;
        N(0, noise_std) on hits, clipped to [0, max range].

        The noise of beam k of UAV i in scan j of a trial with seed s is a function of
        (s, j, i, k) alone (`_normal`: splitmix64 of the key, Box–Muller), so a decimated scan
        reads exactly the decimated beams of the full one and casting extra scans changes no
        other scan. `key` = (s, j); None:
        no noise."""
        idx = np.arange(raw.shape[1], dtype=np.int64) if beams is None else np.asarray(beams, dtype=np.int64)
        sigma = self.config.noise_std if key is not None else 0.0
        seed, scan = key if key is not None else (0, 0)
        out = np.empty(raw.shape, dtype=np.float32)
        _readings(np.ascontiguousarray(raw, dtype=float), idx, self.config.max_range, sigma,
                  np.uint64(seed % 2**64), np.uint64(scan % 2**64), out)
        return out


_GOLDEN = np.uint64(0x9E3779B97F4A7C15)


@njit(cache=True, inline="always")
def _splitmix(x: np.uint64) -> np.uint64:
    x = x + _GOLDEN
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


@njit(cache=True, inline="always")
def _scan_base(seed: np.uint64, scan: np.uint64) -> np.uint64:
    return _splitmix(_splitmix(seed ^ np.uint64(0x5CA7)) ^ _splitmix(scan))


@njit(cache=True, inline="always")
def _normal(base: np.uint64, uav: int, beam: int) -> float:
    h = _splitmix(base ^ (np.uint64(uav) << np.uint64(12)) ^ np.uint64(beam))
    h2 = _splitmix(h)
    u1 = (float(np.int64(h >> np.uint64(11))) + 1.0) * (1.0 / 9007199254740992.0)  # (0, 1]
    u2 = float(np.int64(h2 >> np.uint64(11))) * (1.0 / 9007199254740992.0)  # [0, 1)
    return math.sqrt(-2.0 * math.log(u1)) * math.cos(2.0 * math.pi * u2)


@njit(cache=True)
def _readings(raw: np.ndarray, beams: np.ndarray, max_range: float, sigma: float, seed: np.uint64,
              scan: np.uint64, out: np.ndarray) -> None:
    base = _scan_base(seed, scan)
    for i in range(raw.shape[0]):
        for c in range(raw.shape[1]):
            r = raw[i, c]
            if r < 0.0 or r > max_range:
                out[i, c] = max_range
            elif sigma > 0.0:
                x = r + sigma * _normal(base, i, beams[c])
                out[i, c] = 0.0 if x < 0.0 else (max_range if x > max_range else x)
            else:
                out[i, c] = r
