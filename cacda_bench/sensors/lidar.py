"""The Hokuyo UST-05LX ring (assets/ust05lx): 1025 rangefinder beams over 270°, 5 m range.

The ring is built from MuJoCo rangefinder sensors, but MuJoCo evaluates sensors at every physics
step, which for 6 x 1025 beams costs ~14x the physics. So the world compiles with sensors disabled
and the ring is evaluated only when a scan is due, through the batched path `mj_multiRay` (one
call per UAV from the ring's origin along the 1025 site z axes, excluding the carrying body):
the same rays the rangefinders cast, and a test checks the values agree in every scene.

Readings: the distance to the first hit; a beam that hits nothing within `max_range` reads
`max_range` (MuJoCo's rangefinder reads −1); Gaussian range noise N(0, σ) on hits (datasheet
accuracy ±40 mm, taken as 2σ: σ = 20 mm), clipped to [0, max_range].

Down-sampling 1025 -> 512 (paper §3.3.1): decimation, beams 0, 2, ..., 1022 (the last beam,
+135°, is dropped), so the 512 policy beams are exact raw beams at −135° + k·(270/512)°·... no
interpolation: the 2-D trainer casts exactly these 512 directions.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import mujoco
import numpy as np

from cacda_bench.model.builder import lidar_spec, uav_prefix
from cacda_bench.model.vehicle import VehicleAsset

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
        self.body = np.array([model.body(uav_prefix(i) + "base_link").id for i in range(n_uavs)])
        vspec = vehicle.spec()
        mount = vspec.site("lidar_mount")
        Rm = np.empty(9)
        mujoco.mju_quat2Mat(Rm, np.asarray(mount.quat, dtype=float))
        self._dirs_body = np.ascontiguousarray(ring_directions() @ Rm.reshape(3, 3).T)
        self._origin_body = np.asarray(mount.pos, dtype=float)
        self._geomid = np.zeros(RAW_BEAMS, dtype=np.int32)
        self._dist = np.zeros(RAW_BEAMS)

    def raw(self, data: mujoco.MjData, beams: np.ndarray | None = None) -> np.ndarray:
        """(n, len(beams)) distances (m; −1 for no hit within max range), noiseless, at the poses
        in `data` (run `mj_kinematics` first if qpos changed since the last forward pass)."""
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

    def readings(self, raw: np.ndarray, rng: np.random.Generator | None,
                 beams: np.ndarray | None = None) -> np.ndarray:
        """Raw distances -> readings: misses and hits beyond range read max range; noise on hits.

        The noise is drawn for all 1025 beams of every UAV and `beams` picks the ones in `raw`,
        so a decimated scan reads exactly the decimated beams of the full one."""
        r = self.config.max_range
        miss = (raw < 0.0) | (raw > r)
        out = np.where(miss, r, raw)
        if rng is not None and self.config.noise_std > 0.0:
            noise = rng.normal(0.0, self.config.noise_std, (raw.shape[0], RAW_BEAMS))
            if beams is not None:
                noise = noise[:, beams]
            out = np.where(miss, r, np.clip(out + noise, 0.0, r))
        return out.astype(np.float32)
