"""Random obstacle fields (`python -m cacda_bench.train METHOD --random-obstacles`): every reset of an
environment leaves each of the scene's obstacles out or gives it a new shape (a disc or a convex
polygon of 3 to MAX_VERTS vertices) about its jittered place. Each field is valid footprints near the
scene's places, fresh per reset and per environment, clear of every start and goal; what the UAVs sense
and hit is that environment's field; a fixed field draws nothing; a scene without obstacles refuses it
by name. (The draws resume exactly: test_shift_layout.py; a resume that redraws starts a new stage:
test_stage_settings.py.)"""

from __future__ import annotations

import math

import numpy as np
import pytest

from cacda_bench.errors import UserInputError
from cacda_bench.model.geometry import Circle, FootprintSet, Polygon, is_convex_ccw
from cacda_bench.task.observation import LIDAR_RANGE
from cacda_bench.train.obstacles import (
    DISC_RADIUS,
    JITTER,
    MAX_VERTS,
    MIN_GAP,
    POLY_RADIUS,
    random_convex_polygon,
)
from cacda_bench.train.sim2d import COLLIDED, LAYOUT_CLEARANCE, Sim2D, Sim2DConfig, _squares, cast


def test_random_polygons_are_convex_counter_clockwise_and_within_their_circle() -> None:
    rng = np.random.default_rng(3)
    counts = set()
    for _ in range(300):
        v = random_convex_polygon(rng)
        counts.add(len(v))
        assert is_convex_ccw(tuple(map(tuple, v)))
        assert np.hypot(*v.T).max() <= POLY_RADIUS[1] + 1e-12
        edges = np.hypot(*(np.roll(v, -1, axis=0) - v).T)
        # the shortest chord of MIN_GAP on the smallest circle, shortened at most by the stretch's 0.25
        assert edges.min() > 0.25 * 2 * POLY_RADIUS[0] * math.sin(MIN_GAP / 2) - 1e-12
    assert counts == set(range(3, MAX_VERTS + 1))


@pytest.mark.parametrize("rotate, shift", [(False, 0.0), (True, 5.0)])
def test_each_reset_draws_a_fresh_valid_field_near_the_scenes_places(rotate: bool, shift: float) -> None:
    sim = Sim2D(Sim2DConfig(scene="stage2", n_envs=2, rotate=rotate, shift=shift, random_obstacles=True,
                            seed=2))
    fields = set()
    kinds: list[bool] = []
    dropped: list[float] = []
    for k in range(20):
        e = k % 2
        sim.reset_env(e)
        shapes = sim.obstacles.footprints(e)
        present = sim.obstacles.present(e)
        assert len(shapes) == present.sum()
        dropped.append(1.0 - present.mean())
        for sh, centre in zip(shapes, sim.obstacle_centres[present], strict=True):
            if isinstance(sh, Circle):
                assert DISC_RADIUS[0] <= sh.radius <= DISC_RADIUS[1]
                assert math.dist(sh.center, centre) <= JITTER + 1e-12
            else:
                assert 3 <= len(sh.vertices) <= MAX_VERTS and is_convex_ccw(sh.vertices)
                assert np.hypot(*(np.asarray(sh.vertices) - centre).T).max() <= JITTER + POLY_RADIUS[1] + 1e-9
            kinds.append(isinstance(sh, Circle))
        clear = FootprintSet(shapes).distances(np.vstack([sim.pos[e], sim.env_goals[e]])).min()
        assert clear >= LAYOUT_CLEARANCE
        fields.add(sim.obstacles.verts[e].tobytes() + sim.obstacles.circ[e].tobytes())
    assert len(fields) == 20
    assert 0 < np.mean(kinds) < 1  # discs and polygons both
    assert 0 < np.mean(dropped) < 0.5  # some obstacles left out, most kept (DROP_SHARE of them)


def test_the_uavs_sense_and_hit_their_own_environments_field() -> None:
    """The first scan after a reset equals a scan of the field built as footprint objects; a UAV set
    inside one of its environment's polygons collides there, and in no other environment."""
    sim = Sim2D(Sim2DConfig(scene="stage2", n_envs=3, random_obstacles=True, seed=9))
    for e in range(sim.E):
        fs = FootprintSet(sim.obstacles.footprints(e))
        sq = np.empty((sim.N, 4, 2))
        _squares(sim.pos[e], sim.yaw[e], sq)
        bound = sim.obstacles.bound[e]
        buf = np.empty(len(sim.angles))
        for i in range(sim.N):
            cast(sim.pos[e, i, 0], sim.pos[e, i, 1], sim.yaw[e, i], sim.angles, LIDAR_RANGE, fs.kind, fs.circ,
                 fs.verts if fs.verts.size else np.zeros((1, 2)), fs.start, bound, sq, i, buf)
            np.testing.assert_array_equal(sim.lidar[e, i, -1], buf)
    poly = next(sh for sh in sim.obstacles.footprints(0) if isinstance(sh, Polygon))
    inside = np.mean(np.asarray(poly.vertices), axis=0)
    clear = [e for e in (1, 2)
             if FootprintSet(sim.obstacles.footprints(e)).distances(inside[None]).min() > 0.6]
    assert clear  # the seed gives another environment with nothing there
    sim.pos[:, 0] = inside  # the other UAVs stay at their starts, metres away
    sim.step(np.zeros((sim.E, sim.N, 2)))
    assert sim.status[0, 0] == COLLIDED
    assert all(sim.status[e, 0] != COLLIDED for e in clear)


def test_a_fixed_field_draws_nothing_and_is_the_scenes() -> None:
    sim = Sim2D(Sim2DConfig(scene="stage2", n_envs=2, rotate=True, shift=5.0, seed=1))
    state = sim.obstacle_rng.bit_generator.state
    for e in (0, 1, 0):
        sim.reset_env(e)
    assert sim.obstacle_rng.bit_generator.state == state
    for e in range(2):
        assert sim.obstacles.footprints(e) == [o.shape for o in sim.scene.obstacles]


def test_a_scene_without_obstacles_refuses_random_obstacles_by_name() -> None:
    with pytest.raises(UserInputError, match=r"random obstacles: stage1_v1 has no obstacles"):
        Sim2D(Sim2DConfig(scene="stage1", n_envs=1, lidar=False, random_obstacles=True))
