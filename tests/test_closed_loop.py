"""The whole stack in closed loop: offboard setpoints -> PX4 cascade -> plant -> MuJoCo."""

from __future__ import annotations

import numpy as np
import pytest

from cacda_bench.errors import SimulationUnstable
from cacda_bench.model.scene import available_scenes, load_scene
from cacda_bench.px4 import layout
from cacda_bench.sim.world import Sim
from tests.conftest import fly

STEP_AT = 1.0


def _step_profile(vx: float = 1.0, wz: float = 0.0):
    return lambda t: (vx, wz) if t >= STEP_AT - 1e-9 else (0.0, 0.0)


def test_hover_30s_drifts_less_than_5cm(hover_sim: Sim) -> None:
    rows = fly(hover_sim, lambda t: (0.0, 0.0), 30.0, record_every=25)
    start = np.array([0.0, 0.0, 2.0])
    drift = np.linalg.norm(rows[:, 1:4] - start, axis=1).max()
    assert drift < 0.05
    assert hover_sim.mode(0) == "OFFBOARD"


def _t90_and_overshoot(rows: np.ndarray) -> tuple[float, float]:
    after = rows[:, 0] >= STEP_AT
    t, v = rows[after, 0] - STEP_AT, rows[after, 4]
    i90 = int(np.argmax(v >= 0.9))
    return float(t[i90]), float(v.max() - 1.0)


def test_body_x_step_full_plant(hover_sim: Sim) -> None:
    """With Gazebo's rotor drag (0.56 N per m/s here) against MPC_XY_VEL_P_ACC = 1.8, the 90 %
    point comes at ~1.67 s, not 1.5 s (see the closing note of issue 2 / README)."""
    rows = fly(hover_sim, _step_profile(), 5.0)
    t90, overshoot = _t90_and_overshoot(rows)
    assert t90 <= 1.75
    assert overshoot < 0.15


def test_body_x_step_without_rotor_drag_within_1_5s(hover_sim: Sim) -> None:
    hover_sim.C[layout.C_DRAG] = 0.0
    rows = fly(hover_sim, _step_profile(), 5.0)
    t90, overshoot = _t90_and_overshoot(rows)
    assert t90 <= 1.5
    assert overshoot < 0.15


def test_yaw_rate_step_tracked_within_10_percent_after_1s(hover_sim: Sim) -> None:
    rows = fly(hover_sim, _step_profile(0.0, 0.5), 4.0)
    late = rows[rows[:, 0] >= STEP_AT + 1.0, 8]
    assert np.all(np.abs(late - 0.5) <= 0.05)


def test_altitude_holds_while_flying_and_turning(hover_sim: Sim) -> None:
    rows = fly(hover_sim, lambda t: (1.0, 0.5 if t > 3.0 else 0.0), 20.0, noise_std=0.1, seed=3,
               record_every=5)
    assert np.all(np.abs(rows[:, 3] - 2.0) <= 0.1)
    assert np.linalg.norm(rows[-1, 4:6]) > 0.8


# the scene invariants, over every shipped scene file
SCENES = available_scenes()


@pytest.mark.parametrize("scene", SCENES)
def test_same_seed_bit_identical(scene: str) -> None:
    a = fly(Sim(load_scene(scene)), _step_profile(1.0, 0.3), 2.0, noise_std=0.1, seed=7, record_every=5)
    b = fly(Sim(load_scene(scene)), _step_profile(1.0, 0.3), 2.0, noise_std=0.1, seed=7, record_every=5)
    assert a.tobytes() == b.tobytes()


@pytest.mark.parametrize("scene", SCENES)
def test_reset_is_independent_of_history(scene: str) -> None:
    sim = Sim(load_scene(scene))
    fresh = sim.data.qpos.copy(), sim.X.copy()
    fly(sim, _step_profile(), 2.0)
    sim.reset()
    assert np.array_equal(sim.data.qpos, fresh[0])
    assert np.array_equal(sim.X, fresh[1], equal_nan=True)


@pytest.mark.parametrize("scene", SCENES)
def test_no_mujoco_warning(scene: str) -> None:
    sim = Sim(load_scene(scene))
    fly(sim, _step_profile(1.0, 0.5), 3.0, record_every=25)
    assert all(w.number == 0 for w in sim.data.warning)


def test_unstable_physics_is_raised_with_uav_and_time(hover_sim: Sim) -> None:
    hover_sim.data.qvel[0] = np.nan
    with pytest.raises(SimulationUnstable, match=r"t=0\.\d+ s in uav0"):
        hover_sim.advance(5)
