"""Physics sanity of the plant and the assets: hover, motor lag, free fall, yaw torque signs."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from cacda_bench.model.builder import GRAVITY
from cacda_bench.model.vehicle import available_vehicles, load_vehicle
from cacda_bench.px4 import layout
from cacda_bench.px4.cascade import rotor_speed_update
from cacda_bench.sim.world import Sim

VEHICLES = available_vehicles()


def test_vehicles_shipped() -> None:
    assert {"iris", "f450"} <= set(VEHICLES)


@pytest.mark.parametrize("name", VEHICLES)
def test_asset_compiles_without_warnings_and_agrees_with_plant(name: str) -> None:
    v = load_vehicle(name)
    m = mujoco.MjModel.from_xml_path(str(v.xml_path))
    d = mujoco.MjData(m)
    mujoco.mj_step(m, d)
    assert all(w.number == 0 for w in d.warning)
    assert v.mass == pytest.approx(float(m.body_subtreemass[m.body("base_link").id]))
    for i in range(4):
        gear = m.actuator(f"motor{i}").gear
        assert gear[5] == pytest.approx(-v.plant.rotor_direction[i] * v.plant.moment_constant)
    assert 0.2 < v.hover_command(GRAVITY) < 0.9


def test_iris_matches_gazebo_sitl() -> None:
    v = load_vehicle("iris")
    assert v.mass == pytest.approx(1.5 + 0.015 + 4 * 0.005 + 0.01)
    assert v.plant.motor_constant == 5.84e-06
    assert (v.plant.time_constant_up, v.plant.time_constant_down) == (0.0125, 0.025)
    assert v.plant.omega_ref(0.0) == 100.0 and v.plant.omega_ref(1.0) == 1100.0
    assert v.hover_command(GRAVITY) == pytest.approx(0.71, abs=0.01)  # px4_cascade.md §7.1


@pytest.mark.parametrize("tau_name", ["up", "down"])
def test_motor_step_reaches_63_percent_at_time_constant(tau_name: str) -> None:
    v = load_vehicle("iris").plant
    tau = v.time_constant_up if tau_name == "up" else v.time_constant_down
    w0, w1 = (100.0, 900.0) if tau_name == "up" else (900.0, 100.0)
    dt = tau / 50
    w = w0
    for _ in range(50):
        w = rotor_speed_update(w, w1, dt, v.time_constant_up, v.time_constant_down)
    assert (w - w0) / (w1 - w0) == pytest.approx(1 - math.exp(-1), abs=1e-12)


def test_hover_at_hover_command_thrust_equals_weight() -> None:
    sim = Sim("hover")
    sim.X[0, layout.X_MODE] = layout.MODE_OFFBOARD
    total = float(np.sum(sim.X[0, layout.X_THRUST:layout.X_THRUST + 4]))
    sim.advance(1)
    total = float(np.sum(sim.X[0, layout.X_THRUST:layout.X_THRUST + 4]))
    assert total == pytest.approx(sim.vehicle.mass * GRAVITY, rel=1e-3)


def test_free_fall_when_disarmed() -> None:
    sim = Sim("hover")
    sim.disarm(0)
    z0 = sim.positions()[0, 2]
    # rotors spin down with tau_down; after they are slow the body falls at g
    sim.advance(100)  # 0.4 s
    assert np.all(sim.X[0, layout.X_U:layout.X_U + 4] == 0.0)
    t0, z1, v1 = sim.time, sim.positions()[0, 2], sim.velocities()[0, 2]
    n = 50
    sim.advance(n)  # 0.2 s more, still airborne
    h = sim.timing.physics_dt
    z2 = sim.positions()[0, 2]
    residual_thrust = float(np.sum(sim.X[0, layout.X_THRUST:layout.X_THRUST + 4]))
    assert residual_thrust < 1e-4 * sim.vehicle.mass * GRAVITY
    # MuJoCo's semi-implicit Euler: z_n = z_0 + n v_0 h - g h^2 n (n + 1) / 2
    assert sim.time - t0 == pytest.approx(n * h)
    assert z2 == pytest.approx(z1 + n * v1 * h - GRAVITY * h * h * n * (n + 1) / 2, abs=1e-6)
    assert z0 > z1 > z2


@pytest.mark.parametrize("rotor", range(4))
def test_yaw_torque_sign_per_spin_direction(rotor: int) -> None:
    """A CCW rotor's drag torque turns the body clockwise (negative z, FLU), and vice versa."""
    v = load_vehicle("iris")
    m = mujoco.MjModel.from_xml_path(str(v.xml_path))
    m.opt.gravity[:] = 0.0
    d = mujoco.MjData(m)
    d.ctrl[rotor] = 1.0
    mujoco.mj_step(m, d)
    wz = d.qvel[5]
    assert np.sign(wz) == -v.plant.rotor_direction[rotor]
