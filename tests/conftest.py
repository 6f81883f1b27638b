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


# The fast tier (`python -m pytest -m "not slow"`) leaves out what trains, builds wheels or starts
# processes: whole modules of tiny training runs, and, elsewhere, the tests whose names say they
# resume, interrupt or start servers. The full suite runs everything.
SLOW_MODULES = {
    "test_average", "test_carry_optimizer", "test_clearance", "test_comm_range", "test_critic_fit",
    "test_critic_lr", "test_gae_lambda", "test_goal_floor", "test_goal_obstacles", "test_goal_starts",
    "test_grad_noise", "test_moving_obstacles", "test_proximity", "test_random_obstacles", "test_rehearsal",
    "test_rotate_layout", "test_scale", "test_scatter_obstacles", "test_select", "test_selection_noise",
    "test_shift_layout", "test_sigma", "test_spread", "test_t_max", "test_uav_subsets", "test_packaging",
}
SLOW_WORDS = ("resume", "stop_signal", "ctrl_c", "killed", "main_job", "interrupted", "smoke_run",
              "another_learner", "sigterm", "ray_", "same_bytes", "stop_at_iteration", "refuses_a_folder",
              "records_which_network", "precision", "new_stage", "long_trial", "closed_loop", "step_response",
              "offboard_flight", "before_arming", "in_flight", "per_link", "several_vehicles",
              "non_finite_command", "viewer", "progress_counts", "eval_over_a_family", "every_collision_gets",
              "foxglove_layout")


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    for item in items:
        module = item.module.__name__.rsplit(".", 1)[-1] if item.module is not None else ""
        if module in SLOW_MODULES or any(w in item.name for w in SLOW_WORDS):
            item.add_marker(pytest.mark.slow)
