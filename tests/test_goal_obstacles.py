"""Goal obstacles (`python -m cacda_bench.train METHOD --random-obstacles --goal-obstacles K`, ours):
every reset of a random field also puts K random shapes 2-6 m before random UAVs' goals, within 45 deg
of the way back to the start, clear of every start and goal. They are valid footprints in the slots
between the field and the movers, fresh per reset; the UAVs sense and hit them; K = 0 draws nothing
(the trainer flies as before); bad counts and goal obstacles without random fields are refused by name;
the draws resume exactly. (A resume that adds them trains on as a new stage: test_random_obstacles.py.)"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cacda_bench.errors import UserInputError
from cacda_bench.model.geometry import FootprintSet, Polygon
from cacda_bench.train.__main__ import main as train_main
from cacda_bench.train.obstacles import ABSENT, DISC_RADIUS, JITTER, POLY_RADIUS
from cacda_bench.train.sim2d import (
    COLLIDED,
    GOAL_OBSTACLE_DIST,
    GOAL_OBSTACLE_SPREAD,
    LAYOUT_CLEARANCE,
    Sim2D,
    Sim2DConfig,
)

K = 3


def _sim(**kw: object) -> Sim2D:
    cfg = dict(scene="stage2", n_envs=2, rotate=True, shift=5.0, random_obstacles=True, goal_obstacles=K,
               seed=5) | kw
    return Sim2D(Sim2DConfig(**cfg))  # type: ignore[arg-type]


def test_goal_obstacle_centres_are_2_to_6_m_before_a_goal_within_45_deg_of_the_way_back() -> None:
    sim = _sim()
    starts, goals = sim.pos[0].copy(), sim.env_goals[0]  # as reset left them: every UAV at its start
    back = starts - goals
    used = set()
    for _ in range(200):
        for c in sim._goal_obstacle_centres(starts, goals):
            d = np.hypot(*(c - goals).T)
            cos = np.sum((c - goals) * back, axis=1) / (d * np.hypot(*back.T))
            ok = ((d >= GOAL_OBSTACLE_DIST[0] - 1e-9) & (d <= GOAL_OBSTACLE_DIST[1] + 1e-9)
                  & (cos >= math.cos(GOAL_OBSTACLE_SPREAD) - 1e-9))
            assert ok.any()
            used.update(np.flatnonzero(ok).tolist())
    assert used == set(range(sim.N))  # every UAV's goal gets them


def test_goal_obstacles_are_drawn_near_goals_clear_of_every_start_and_goal_fresh_per_reset() -> None:
    sim = _sim()
    n_field = sim.footprints.size
    assert sim.movers.first == n_field + K
    reach = GOAL_OBSTACLE_DIST[1] + JITTER + max(POLY_RADIUS[1], DISC_RADIUS[1])
    seen = set()
    for k in range(40):
        e = k % 2
        sim.reset_env(e)
        assert sim.obstacles.present(e)[n_field:].all()  # none left out, unlike the field's
        shapes = sim.obstacles.footprints(e)[-K:]  # the last slots (no movers here)
        starts, goals = sim.pos[e].copy(), sim.env_goals[e]  # just reset: every UAV at its start
        for sh in shapes:
            pts = np.array(sh.vertices) if isinstance(sh, Polygon) else np.array([sh.center])
            assert np.hypot(*(pts[:, None] - goals[None]).T).max(axis=1).min() <= reach  # by some goal
            seen.add(tuple(np.round(pts[0], 6)))
        # every start and goal keeps the layout clearance from the field and the goal obstacles alike
        fs = FootprintSet(sim.obstacles.footprints(e))
        assert fs.distances(np.vstack([starts, goals])).min() >= LAYOUT_CLEARANCE - 1e-9
    assert len(seen) == 40 * K  # fresh at every reset


def test_the_uavs_sense_and_hit_the_goal_obstacles() -> None:
    sim = _sim(n_envs=1, visibility="full")
    n_field = sim.footprints.size
    ob = sim.obstacles
    # leave only one goal obstacle, a disc, in the environment, 3 m ahead of UAV 0 on its heading
    ob.kind[0, :] = 0
    ob.circ[0, :] = ob.bound[0, :] = ABSENT
    p, yaw = sim.pos[0, 0].copy(), float(sim.yaw[0, 0])
    ahead = p + 3.0 * np.array([math.cos(yaw), math.sin(yaw)])
    ob.circ[0, n_field] = ob.bound[0, n_field] = (ahead[0], ahead[1], 0.8)
    sim.step(np.zeros((1, sim.N, 2)))
    front = sim.lidar[0, 0, -1][np.argmin(np.abs(np.angle(np.exp(1j * sim.angles))))]
    assert front == pytest.approx(3.0 - 0.8, abs=0.05)
    for _ in range(40):  # straight on at full speed, into it
        a = np.zeros((1, sim.N, 2))
        a[0, 0, 0] = 1.0
        sim.step(a)
        if sim.status[0, 0] == COLLIDED:
            break
    assert sim.status[0, 0] == COLLIDED


def test_no_goal_obstacles_draw_nothing() -> None:
    sim = _sim(goal_obstacles=0)
    state = sim.goal_obstacle_rng.bit_generator.state
    for k in range(10):
        sim.reset_env(k % 2)
    assert sim.goal_obstacle_rng.bit_generator.state == state
    assert sim.movers.first == sim.footprints.size


@pytest.mark.parametrize("scatter", [False, True])
def test_goal_obstacles_resume_exactly_about_placed_or_scattered_fields(scatter: bool) -> None:
    a = _sim(scatter_obstacles=scatter)
    a.reset_env(0)
    b = _sim(scatter_obstacles=scatter)
    b.load_state_dict(a.state_dict())
    for sim in (a, b):
        sim.reset_env(1)
        sim.step(np.full((2, sim.N, 2), 0.5))
    for name in ("pos", "lidar", "env_goals"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    for name in ("verts", "circ", "kind", "start", "bound"):
        np.testing.assert_array_equal(getattr(a.obstacles, name), getattr(b.obstacles, name))


def test_bad_goal_obstacles_are_refused_by_name(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(UserInputError, match="goal obstacles -1: expected a whole number"):
        _sim(goal_obstacles=-1)
    with pytest.raises(UserInputError, match="only with random obstacle fields"):
        _sim(random_obstacles=False)
    assert train_main(["ppo-nc", "--goal-obstacles", "2", "--out", "/nonexistent/x"]) == 2
    err = capsys.readouterr().err
    assert "--goal-obstacles 2: only with random obstacle fields (--random-obstacles)" in err
    assert train_main(["ppo-nc", "--random-obstacles", "--goal-obstacles", "99",
                       "--out", "/nonexistent/x"]) == 2
    assert "--goal-obstacles 99: expected a whole number of goal obstacles, 0 to 6" in capsys.readouterr().err
