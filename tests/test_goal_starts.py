"""Goal starts (`python -m cacda_bench.train METHOD --goal-starts P`, ours): every reset moves each UAV's
start, with probability P, to 1-5 m from its own goal at a random bearing and heading, clear of the
obstacles, the other starts and the goals; the goals and the static obstacle field stay as without it
(the moving discs are drawn across the starts); P = 0 draws nothing; the draws resume exactly (a
resume that changes P: test_stage_settings.py); a P outside [0, 1] is refused by name."""

from __future__ import annotations

import numpy as np
import pytest

from cacda_bench.errors import UserInputError
from cacda_bench.model.geometry import FootprintSet
from cacda_bench.task.layout import Layout
from cacda_bench.train.__main__ import main as train_main
from cacda_bench.train.sim2d import (
    GOAL_START_DIST,
    GOAL_START_SPACING,
    LAYOUT_CLEARANCE,
    Sim2D,
    Sim2DConfig,
)

FIELD = dict(scene="stage2", n_envs=2, rotate=True, shift=5.0, random_obstacles=True, goal_obstacles=3,
             moving_obstacles=1, seed=3)


def _sim(**kw: object) -> Sim2D:
    return Sim2D(Sim2DConfig(**(FIELD | kw)))  # type: ignore[arg-type]


def test_moved_starts_lie_near_their_goals_and_clear_of_everything_else() -> None:
    plain, moved = _sim(), _sim(goal_starts=0.5)
    lo, hi = GOAL_START_DIST
    n_moved = 0
    for k in range(30):
        e = k % 2
        plain.reset_env(e)
        moved.reset_env(e)
        # the layout (goals, static obstacles) comes from the same draws as without goal starts; the
        # moving disc is drawn to cross the UAVs' starts, so it may differ
        np.testing.assert_array_equal(moved.env_goals[e], plain.env_goals[e])
        f = moved.movers.first
        np.testing.assert_array_equal(moved.obstacles.circ[e, :f], plain.obstacles.circ[e, :f])
        np.testing.assert_array_equal(moved.obstacles.verts[e], plain.obstacles.verts[e])
        changed = np.any(moved.pos[e] != plain.pos[e], axis=1)
        n_moved += int(changed.sum())
        d_goal = np.hypot(*(moved.pos[e] - moved.env_goals[e]).T)
        assert np.all((d_goal[changed] >= lo - 1e-9) & (d_goal[changed] <= hi + 1e-9))
        static = FootprintSet(moved.obstacles.footprints(e)[:moved.movers.first])
        assert static.distances(moved.pos[e][changed]).min(initial=np.inf) >= LAYOUT_CLEARANCE - 1e-9
        for i in np.flatnonzero(changed):
            others = np.vstack([np.delete(moved.pos[e], i, axis=0), np.delete(moved.env_goals[e], i, axis=0)])
            assert np.hypot(*(others - moved.pos[e, i]).T).min() >= GOAL_START_SPACING - 1e-9
        # the reward's progress term starts from the moved start
        np.testing.assert_allclose(moved.prev_dist[e], d_goal)
    # about half of 30 x 12 UAVs are drawn to move; a draw that stays blocked keeps its start
    assert 0.3 * 360 < n_moved < 0.6 * 360


def test_no_goal_starts_draws_nothing_and_the_draws_resume_exactly() -> None:
    sim = _sim()
    before = dict(sim.goal_start_rng.bit_generator.state)
    for e in range(2):
        sim.reset_env(e)
    assert sim.goal_start_rng.bit_generator.state == before
    a = _sim(goal_starts=0.5)
    a.reset_env(0)
    saved = a.state_dict()
    b = _sim(goal_starts=0.5)
    b.load_state_dict(saved)
    a.reset_env(1)
    b.reset_env(1)
    np.testing.assert_array_equal(a.pos, b.pos)
    np.testing.assert_array_equal(a.yaw, b.yaw)
    assert Layout.of({}).goal_starts == 0.0  # a file recorded before goal starts: none


@pytest.mark.parametrize("p", [-0.1, 1.5, float("nan")])
def test_a_share_outside_zero_to_one_is_refused_by_name(p: float, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(UserInputError, match="goal starts"):
        _sim(goal_starts=p)
    assert train_main(["cacda-crl", "--goal-starts", str(p), "--out", "/nonexistent/x"]) == 2
    assert f"--goal-starts {p}: expected a share of the UAVs, 0 to 1" in capsys.readouterr().err
