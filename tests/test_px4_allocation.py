"""Control allocation: PX4's normalized iris mix (px4_cascade.md §5) and desaturation."""

from __future__ import annotations

import numpy as np
import pytest

from cacda_bench.model.vehicle import load_vehicle
from cacda_bench.px4.allocation import allocate, allocation_from_params
from cacda_bench.px4.params import Px4Params


@pytest.fixture(scope="module")
def iris_alloc():
    return allocation_from_params(Px4Params().merged_with_file(load_vehicle("iris").airframe_params))


def test_iris_normalized_mix_matches_px4(iris_alloc) -> None:
    expected = np.array([  # roll, pitch, yaw, Tz per motor
        [-0.495, 0.707, 0.765, -1.0],
        [0.495, -0.707, 1.0, -1.0],
        [0.495, 0.707, -0.765, -1.0],
        [-0.495, -0.707, -1.0, -1.0],
    ])
    got = iris_alloc.mix[:, [0, 1, 2, 5]]
    assert got == pytest.approx(expected, abs=1e-3)


def _alloc(a, c):
    u = np.empty(4)
    un = np.empty(3)
    allocate(a.mix, a.allocated_matrix, np.asarray(c, dtype=float), u, un)
    return u, un


def test_hover_thrust_maps_to_motor_command(iris_alloc) -> None:
    u, un = _alloc(iris_alloc, [0, 0, 0, 0, 0, -0.5])
    assert u == pytest.approx(np.full(4, 0.5))
    assert un == pytest.approx(np.zeros(3), abs=1e-12)


def test_unsaturated_torque_is_delivered(iris_alloc) -> None:
    c = [0.05, -0.03, 0.02, 0, 0, -0.5]
    u, un = _alloc(iris_alloc, c)
    delivered = iris_alloc.allocated_matrix @ u
    assert delivered[:3] == pytest.approx(c[:3], abs=1e-9)
    assert np.all((u >= 0) & (u <= 1))


@pytest.mark.parametrize("seed", range(20))
def test_outputs_stay_in_range_and_saturation_is_flagged(iris_alloc, seed: int) -> None:
    rng = np.random.default_rng(seed)
    c = np.concatenate([rng.uniform(-1, 1, 3), [0, 0], [-rng.uniform(0, 1)]])
    u, un = _alloc(iris_alloc, c)
    assert np.all((u >= 0.0) & (u <= 1.0))
    delivered = iris_alloc.allocated_matrix @ u
    assert un == pytest.approx(c[:3] - delivered[:3], abs=1e-12)


def test_yaw_is_given_up_first_at_full_thrust(iris_alloc) -> None:
    u, un = _alloc(iris_alloc, [0.0, 0.0, 0.5, 0, 0, -1.0])
    assert np.all(u <= 1.0)
    assert un[2] > 0.0  # yaw could not be delivered: flagged for the rate loop's anti-windup
    assert un[0] == pytest.approx(0.0, abs=1e-9) and un[1] == pytest.approx(0.0, abs=1e-9)


def test_effectiveness_quadrotor_x_matches_px4_test() -> None:
    """ActuatorEffectivenessRotorsTest.QuadrotorX."""
    from cacda_bench.px4.allocation import rotor_effectiveness

    pos = np.array([[1, 1, 0], [-1, -1, 0], [1, -1, 0], [-1, 1, 0]], dtype=float)
    E = rotor_effectiveness(pos, np.ones(4), np.array([0.05, 0.05, -0.05, -0.05]))
    expected = np.array([
        [-1.0, 1.0, 1.0, -1.0],
        [1.0, -1.0, 1.0, -1.0],
        [0.05, 0.05, -0.05, -0.05],
        [0, 0, 0, 0],
        [0, 0, 0, 0],
        [-1.0, -1.0, -1.0, -1.0],
    ])
    assert E == pytest.approx(expected, abs=1e-12)


def test_effectiveness_hexarotor_x_matches_px4_test() -> None:
    """ActuatorEffectivenessRotorsTest.HexarotorX."""
    from cacda_bench.px4.allocation import rotor_effectiveness

    pos = np.array([[0, .5, 0], [0, -.5, 0], [.43, -.25, 0], [-.43, .25, 0], [.43, .25, 0],
                    [-.43, -.25, 0]])
    km = np.array([-0.05, 0.05, -0.05, 0.05, 0.05, -0.05])
    E = rotor_effectiveness(pos, np.ones(6), km)
    expected = np.array([
        [-0.5, 0.5, 0.25, -0.25, -0.25, 0.25],
        [0.0, 0.0, 0.43, -0.43, 0.43, -0.43],
        [-0.05, 0.05, -0.05, 0.05, 0.05, -0.05],
        [0] * 6,
        [0] * 6,
        [-1.0] * 6,
    ])
    assert E == pytest.approx(expected, abs=1e-12)
