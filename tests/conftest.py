"""Shared fixtures: closed-loop flight helpers built on the public API."""

from __future__ import annotations

import numpy as np
import pytest

from cacda_bench.offboard.height_pid import HeightPid
from cacda_bench.offboard.mavros import body_velocity_setpoint
from cacda_bench.sim.world import Sim


def fly(sim: Sim, profile, seconds: float, noise_std: float = 0.0, seed: int = 0,
        record_every: int = 1) -> np.ndarray:
    """Fly UAV 0 through the offboard path (MAVROS setpoints + height PID) for `seconds`.

    profile(t) -> (vx, wz) in FLU/ENU. Returns rows [t, x, y, z, vx, vy, vz, yaw, wz] (ENU)
    sampled every `record_every` physics steps.
    """
    rng = np.random.default_rng(seed)
    pid = HeightPid()
    off = sim.timing.offboard_steps
    dt_off = off * sim.timing.physics_dt
    rows = []
    n_ticks = round(seconds / dt_off)
    for _ in range(n_ticks):
        vx, wz = profile(sim.time)
        z = sim.positions()[0, 2] + (rng.normal(0.0, noise_std) if noise_std else 0.0)
        vz = pid.update(sim.scene.altitude, z, dt_off)
        sim.send(0, body_velocity_setpoint(vx, 0.0, vz, wz, target_system=1))
        for _ in range(off // record_every):
            sim.advance(record_every)
            p, v = sim.positions()[0], sim.velocities()[0]
            rows.append([sim.time, *p, *v, sim.yaws()[0], sim.body_rates()[0, 2]])
    return np.array(rows)


@pytest.fixture
def hover_sim() -> Sim:
    return Sim("hover")
