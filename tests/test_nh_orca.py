"""NH-ORCA (policies/orca.py): the effective point's feedback linearisation, its parameters'
checks, finite commands when the linear program is infeasible, and a head-on swap flown by the
kernel on an ideal unicycle; the tracking-polygon variant's controller bounds."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from cacda_bench.errors import UserInputError
from cacda_bench.model.scene import load_scene
from cacda_bench.policies.orca import (
    NhOrcaConfig,
    NhOrcaPolicy,
    TrackingConfig,
    TrackingOrcaPolicy,
    max_tracking_speed,
    track,
)


def _free_scene():
    return load_scene("scene1")


def _step(pol: NhOrcaPolicy, pos: np.ndarray, yaw: np.ndarray, vel: np.ndarray,
          rate: np.ndarray) -> np.ndarray:
    n = len(pos)
    return pol.act(pos, yaw, vel, rate, np.ones(n, bool), np.zeros((0, 2)), np.zeros((0, 2)))


def test_an_unclipped_command_moves_the_effective_point_at_the_chosen_velocity() -> None:
    """v h + D w h_perp = u exactly: the command's effective-point velocity is the ORCA velocity. Alone in
    the scene (others far away), ORCA's choice is the preferred velocity, so the check is against it."""
    scene = _free_scene()
    D = 0.4
    pol = NhOrcaPolicy(scene, NhOrcaConfig(effective_distance=D, w_max=10.0))
    rng = np.random.default_rng(0)
    checked = 0
    for _ in range(50):
        pos = np.array([[0.0, 0.0]] + [[100.0 + 10 * k, 100.0] for k in range(5)])
        yaw = rng.uniform(-math.pi, math.pi, 6)
        pe = pos[0] + D * np.array([math.cos(yaw[0]), math.sin(yaw[0])])
        goal = np.array(scene.uavs[0].goal)
        g = goal - pe
        pref = g / np.linalg.norm(g)  # more than 1 m from the goal: v_max along it
        out = _step(pol, pos, yaw, np.zeros((6, 2)), np.zeros(6))
        v, w = out[0]
        if not 0.0 < v < 1.0:  # clipped: no exactness to check
            continue
        h = np.array([math.cos(yaw[0]), math.sin(yaw[0])])
        hp = np.array([-h[1], h[0]])
        assert v * h + D * w * hp == pytest.approx(pref, abs=1e-9)
        checked += 1
    assert checked > 10


@pytest.mark.parametrize("field, value", [("radius", -0.1), ("time_horizon", 0.0), ("max_neighbors", 0),
                                          ("effective_distance", 0.0), ("neighbor_dist", float("nan")),
                                          ("margin", -1.0), ("max_neighbors", 2.5)])
def test_out_of_range_parameters_are_refused_naming_them(field: str, value: float) -> None:
    with pytest.raises(UserInputError, match=f"NhOrcaConfig.{field}"):
        NhOrcaConfig(**{field: value})


@pytest.mark.parametrize("field, value", [("radius", -0.1), ("time_horizon", 0.0), ("polygon_samples", 2),
                                          ("tracking_error", 0.0)])
def test_tracking_parameters_are_refused_naming_them(field: str, value: float) -> None:
    with pytest.raises(UserInputError, match=f"TrackingConfig.{field}"):
        TrackingConfig(**{field: value})


def test_an_infeasible_program_gives_finite_commands_and_is_counted() -> None:
    """Six UAVs stacked inside each other's radius, moving at each other: LP2 fails, LP3 answers."""
    scene = _free_scene()
    for pol in (NhOrcaPolicy(scene), TrackingOrcaPolicy(scene)):
        rng = np.random.default_rng(1)
        pos = rng.uniform(-0.3, 0.3, (6, 2))
        vel = -pos * 3.0
        out = _step(pol, pos, rng.uniform(-3, 3, 6), vel, rng.uniform(-1, 1, 6))
        assert np.isfinite(out).all()
        assert (out[:, 0] >= 0).all() and (out[:, 0] <= 1).all() and (np.abs(out[:, 1]) <= 1).all()
        assert pol.stats["lp3_fallbacks"] > 0


def _fly_unicycles(pol: NhOrcaPolicy, pos: np.ndarray, yaw: np.ndarray, goals: np.ndarray,
                   seconds: float, dt: float = 0.1) -> tuple[np.ndarray, float]:
    """Ideal unicycles under the policy: (arrival times, closest centre distance)."""
    n = len(pos)
    arrived = np.full(n, np.nan)
    vel, rate = np.zeros((n, 2)), np.zeros(n)
    closest = np.inf
    for k in range(round(seconds / dt)):
        active = np.isnan(arrived)
        out = pol.act(pos, yaw, vel, rate, active, np.zeros((0, 2)), np.zeros((0, 2)))
        v, w = out[:, 0], out[:, 1]
        vel = np.stack([v * np.cos(yaw), v * np.sin(yaw)], 1)
        rate = w
        pos = pos + vel * dt
        yaw = yaw + w * dt
        d = np.hypot(*(pos[:, None] - pos[None]).transpose(2, 0, 1)) + np.eye(n) * 1e9
        closest = min(closest, float(d.min()))
        done = active & (np.hypot(*(pos - goals).T) < 0.5)
        arrived[done] = (k + 1) * dt
    return arrived, closest


def test_a_head_on_swap_passes_without_contact() -> None:
    """Two UAVs 12 m apart, heading at each other 0.05 m off the line: both arrive, never within 2 R_s."""
    scene = dataclasses.replace(_free_scene(), uavs=_free_scene().uavs[:1] + _free_scene().uavs[3:4])
    pol = NhOrcaPolicy(scene)
    pos = np.array([s.start for s in scene.uavs], float) + np.array([[0.0, 0.05], [0.0, 0.0]])
    goals = np.array([s.goal for s in scene.uavs], float)
    arrived, closest = _fly_unicycles(pol, pos, np.array([math.pi, 0.0]), goals, 40.0)
    assert np.isfinite(arrived).all()
    assert closest >= 2 * 0.5


def test_tracking_controller_bounds() -> None:
    assert max_tracking_speed(0.0, 0.5, 0.1, 1.0, 1.0) == 1.0
    assert max_tracking_speed(np.pi / 2, 0.5, 0.1, 1.0, 1.0) == pytest.approx(0.090, abs=1e-3)
    v, w = track(np.array([0.0, 0.5]), 0.0, 0.5, 1.0, 1.0)
    assert 0.0 <= v <= 0.5 and w == pytest.approx(1.0)
    assert track(np.array([0.7, 0.0]), 0.0, 0.5, 1.0, 1.0) == pytest.approx((0.7, 0.0))
