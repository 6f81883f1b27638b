"""A shifted training layout (`python -m cacda_bench.train METHOD --shift-layout D`): every reset moves
the starts and goals (after the turn of `--rotate-layout`) by one vector within D m, redrawn while a
start or goal would lie within LAYOUT_CLEARANCE of an obstacle. The move is rigid and fresh per reset,
keeps the clearance, leaves a turn-only run's draws as they were and resumes exactly (a resume that shifts
starts a new stage: test_stage_settings.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cacda_bench.errors import UserInputError
from cacda_bench.train.__main__ import main as train_main
from cacda_bench.train.sim2d import LAYOUT_CLEARANCE, Sim2D, Sim2DConfig


def _turn_and_shift(sim: Sim2D, e: int) -> tuple[float, np.ndarray]:
    """The angle and shift that carry the scene's starts onto environment e's (checked rigid)."""
    th = sim.yaw[e] - sim.start_yaw
    np.testing.assert_allclose(th, th[0], atol=1e-12)
    c, s = math.cos(th[0]), math.sin(th[0])
    rot = np.array([[c, -s], [s, c]])
    d = sim.pos[e] - sim.starts @ rot.T
    np.testing.assert_allclose(d, np.broadcast_to(d[0], d.shape), atol=1e-9)  # one vector for all UAVs
    np.testing.assert_allclose(sim.env_goals[e], sim.goals @ rot.T + d[0], atol=1e-9)
    return float(th[0]), d[0]


@pytest.mark.parametrize("rotate", [False, True])
def test_the_shift_is_rigid_within_the_disc_fresh_and_keeps_clear_of_the_obstacles(rotate: bool) -> None:
    radius = 8.0
    sim = Sim2D(Sim2DConfig(scene="stage2", n_envs=2, rotate=rotate, shift=radius, seed=5))
    shifts = []
    for k in range(60):
        e = k % 2
        sim.reset_env(e)
        th, d = _turn_and_shift(sim, e)
        if not rotate:
            assert th == 0.0
        assert np.hypot(*d) <= radius + 1e-12
        clear = sim.footprints.distances(np.vstack([sim.pos[e], sim.env_goals[e]])).min()
        assert clear >= LAYOUT_CLEARANCE
        shifts.append(d)
    shifts_a = np.array(shifts)
    assert len({tuple(np.round(d, 9)) for d in shifts}) == len(shifts)
    # a wide disc: both signs on both axes, and some draws past half the radius
    assert (shifts_a.min(axis=0) < 0).all() and (shifts_a.max(axis=0) > 0).all()
    assert np.hypot(*shifts_a.T).max() > radius / 2


def test_a_turn_only_layout_draws_as_before_one_angle_per_reset() -> None:
    """shift 0 draws nothing from the shift stream and keeps the turn's draws (turned-layout runs'
    exact resume depends on it)."""
    sim = Sim2D(Sim2DConfig(scene="stage2", n_envs=3, rotate=True, seed=7))
    shift_state = sim.shift_rng.bit_generator.state
    expected = np.random.default_rng([7, 2]).uniform(0.0, 2.0 * math.pi, 5)
    got = [_turn_and_shift(sim, e)[0] for e in range(3)]
    for e in (0, 2):
        sim.reset_env(e)
        got.append(_turn_and_shift(sim, e)[0])
    np.testing.assert_allclose(np.mod(got, 2 * math.pi), expected, atol=1e-12)
    assert sim.shift_rng.bit_generator.state == shift_state


@pytest.mark.parametrize("random_obstacles", [False, True])
def test_the_shifts_and_fields_resume_exactly(random_obstacles: bool) -> None:
    cfg = Sim2DConfig(scene="stage2", n_envs=2, rotate=True, shift=5.0, random_obstacles=random_obstacles,
                      seed=4)
    a = Sim2D(cfg)
    a.reset_env(0)
    b = Sim2D(cfg)
    b.load_state_dict(a.state_dict())
    for sim in (a, b):
        sim.reset_env(1)
        sim.step(np.full((2, sim.N, 2), 0.5))
    np.testing.assert_array_equal(a.pos, b.pos)
    np.testing.assert_array_equal(a.env_goals, b.env_goals)
    np.testing.assert_array_equal(a.lidar, b.lidar)
    for name in ("verts", "circ", "kind", "start", "bound"):
        np.testing.assert_array_equal(getattr(a.obstacles, name), getattr(b.obstacles, name))


def test_a_negative_or_infinite_shift_is_refused_by_name(capsys: pytest.CaptureFixture[str]) -> None:
    for bad in (-1.0, math.inf):
        with pytest.raises(UserInputError, match=r"shift"):
            Sim2D(Sim2DConfig(scene="stage2", n_envs=1, shift=bad))
    assert train_main(["cacda-drl", "--budget", "100", "--shift-layout", "-2", "--out", "unused"]) == 2
    assert "--shift-layout -2.0" in capsys.readouterr().err
