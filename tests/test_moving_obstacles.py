"""Moving obstacles in the 2-D trainer: a scene's dynamic obstacles (scenes 2-3's cylinders) move by the
scene's own law (model.scene.DynamicObstacle.position) in every environment, are seen by the LiDAR and
hit where they are; random movers (`python -m cacda_bench.train METHOD --moving-obstacles K`, ours) are
fresh per reset, within their ranges, start clear of the UAVs and cross the UAVs' field; a field without
them draws nothing and flies as before; they resume exactly; a non-disc dynamic obstacle and bad counts
are refused by name. (A resumed run that adds them trains on as a new stage: test_random_obstacles.py.)"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from cacda_bench.errors import UserInputError
from cacda_bench.model.geometry import Circle, FootprintSet, Polygon
from cacda_bench.model.scene import load_scene
from cacda_bench.sim.world import Sim
from cacda_bench.task.observation import LIDAR_RANGE
from cacda_bench.train.__main__ import main as train_main
from cacda_bench.train.obstacles import MOVER_MEET_TIME, MOVER_RADIUS, MOVER_SPEED
from cacda_bench.train.sim2d import COLLIDED, LAYOUT_CLEARANCE, Sim2D, Sim2DConfig, _squares, cast


def _hover(sim: Sim2D) -> np.ndarray:
    return np.zeros((sim.E, sim.N, 2))


@pytest.mark.parametrize("scene", ["scene2", "scene3"])
def test_a_scenes_dynamic_obstacle_moves_by_the_scenes_law_in_every_environment(scene: str) -> None:
    sim = Sim2D(Sim2DConfig(scene=scene, n_envs=2, visibility="ring"))
    dyn = sim.scene.dynamic_obstacles[0]
    assert isinstance(dyn.shape, Circle)
    k = len(sim.scene.obstacles)  # the dynamic obstacle's slot, after the static ones
    for step in range(0, 400):
        if step:
            sim.step(_hover(sim))
        want = dyn.position(step * sim.config.dt)
        for e in range(sim.E):
            np.testing.assert_allclose(sim.obstacles.circ[e, k], [*want, dyn.shape.radius], atol=1e-9)
            np.testing.assert_allclose(sim.obstacles.bound[e, k], [*want, dyn.shape.radius], atol=1e-9)
    # it stopped at its end
    np.testing.assert_allclose(sim.obstacles.circ[0, k, :2], dyn.position(1e6), atol=1e-9)


def test_the_trainers_cylinder_is_where_the_benchs_is_at_every_policy_step() -> None:
    """The same scene-2 cylinder in both simulators: MuJoCo's slide-joint body on the bench, the
    trainer's disc slot; the UAVs hover (neither simulator lets them push it)."""
    bench = Sim("scene2")
    sim = Sim2D(Sim2DConfig(scene="scene2", n_envs=1, lidar=False))
    k = len(sim.scene.obstacles)
    for _ in range(220):  # 22 s: it crosses the grid's three lane crossings
        bench.advance(bench.timing.policy_steps)
        sim.step(_hover(sim))
        np.testing.assert_allclose(sim.obstacles.circ[0, k, :2], bench.dynamic_positions()[0], atol=1e-6)


def test_the_lidar_sees_a_mover_where_it_is_and_a_uav_in_its_path_is_hit_when_it_arrives() -> None:
    sim = Sim2D(Sim2DConfig(scene="scene2", n_envs=1))
    dyn = sim.scene.dynamic_obstacles[0]
    r_s = sim.config.reward.R_s
    # UAV 0 parked on the cylinder's path, 6 m along it (the others stay at their starts)
    u = (np.asarray(dyn.end) - np.asarray(dyn.start)) / math.dist(dyn.end, dyn.start)
    spot = np.asarray(dyn.start) + 6.0 * u
    sim.pos[0, 0] = spot
    hit_step = None
    for step in range(1, 120):
        sim.step(_hover(sim))
        # the newest scan is a scan of the scene's footprints with the cylinder where it is now
        fs = FootprintSet([o.shape for o in sim.scene.obstacles]
                          + [Circle(tuple(dyn.position(step * sim.config.dt)), dyn.shape.radius)])
        sq = np.empty((sim.N, 4, 2))
        _squares(sim.pos[0], sim.yaw[0], sq)
        buf = np.empty(len(sim.angles))
        i = 1  # an active UAV
        cast(sim.pos[0, i, 0], sim.pos[0, i, 1], sim.yaw[0, i], sim.angles, LIDAR_RANGE, fs.kind, fs.circ,
             fs.verts, fs.start, sim.obstacles.bound[0], sq, i, buf)
        np.testing.assert_array_equal(sim.lidar[0, i, -1], buf)
        if sim.status[0, 0] == COLLIDED:
            hit_step = step
            break
    # eq. 9: the first policy step at which the cylinder's edge is within R_s of the UAV
    gaps = [math.dist(dyn.position(k * sim.config.dt), spot) - dyn.shape.radius for k in range(1, 120)]
    assert hit_step == 1 + next(k for k, g in enumerate(gaps) if g <= r_s)


def test_random_movers_are_fresh_in_range_clear_of_the_starts_and_cross_the_field() -> None:
    sim = Sim2D(Sim2DConfig(scene="stage2", n_envs=2, moving_obstacles=3, rotate=True, shift=5.0, seed=3))
    m = sim.movers
    assert (m.fixed, m.size, m.first) == (0, 3, len(sim.scene.obstacles))
    seen = set()
    for k in range(12):
        e = k % 2
        sim.reset_env(e)
        seen.add(m.start[e].tobytes())
        assert np.all((MOVER_RADIUS[0] <= m.radius[e]) & (m.radius[e] <= MOVER_RADIUS[1]))
        assert np.all((MOVER_SPEED[0] <= m.speed[e]) & (m.speed[e] <= MOVER_SPEED[1]))
        starts = sim.pos[e]
        centre, reach = starts.mean(axis=0), 0.5 * np.hypot(*(starts - starts.mean(axis=0)).T).max()
        times = np.linspace(*MOVER_MEET_TIME, 251)
        for j in range(m.size):
            gap = np.hypot(*(starts - m.start[e, j]).T).min()
            assert gap >= LAYOUT_CLEARANCE + m.radius[e, j]
            at = np.array([m.positions(np.full(sim.E, t))[e, j] for t in times])
            assert np.hypot(*(at - centre).T).min() <= reach + 0.05  # it passes through the field
        # placed at t = 0 after the reset
        np.testing.assert_array_equal(sim.obstacles.circ[e, m.first:, :2], m.start[e])
    assert len(seen) == 12


def test_without_movers_nothing_is_drawn_and_the_field_is_as_before() -> None:
    sim = Sim2D(Sim2DConfig(scene="stage2", n_envs=2, rotate=True, seed=1))
    state = sim.mover_rng.bit_generator.state
    assert sim.movers.size == 0 and sim.obstacles.kind.shape[1] == len(sim.scene.obstacles)
    for e in (0, 1, 0):
        sim.reset_env(e)
        sim.step(_hover(sim))
    assert sim.mover_rng.bit_generator.state == state


def test_movers_resume_exactly() -> None:
    cfg = Sim2DConfig(scene="stage2", n_envs=2, moving_obstacles=2, random_obstacles=True, seed=4)
    a = Sim2D(cfg)
    for _ in range(30):
        a.step(np.full((2, a.N, 2), 0.5))
    b = Sim2D(cfg)
    b.load_state_dict(a.state_dict())
    for sim in (a, b):
        sim.reset_env(1)
        for _ in range(20):
            sim.step(np.full((2, sim.N, 2), 0.5))
    for name in ("pos", "lidar", "status"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    np.testing.assert_array_equal(a.obstacles.circ, b.obstacles.circ)
    np.testing.assert_array_equal(a.movers.start, b.movers.start)


def test_a_dynamic_polygon_and_bad_counts_are_refused_by_name(capsys: pytest.CaptureFixture[str]) -> None:
    s2 = load_scene("scene2")
    square = Polygon(((-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)))
    boxy = dataclasses.replace(s2, dynamic_obstacles=(dataclasses.replace(s2.dynamic_obstacles[0],
                                                                           shape=square),))
    with pytest.raises(UserInputError, match=r"dynamic_obstacles\[0\]: the 2-D trainer moves discs only"):
        Sim2D(Sim2DConfig(scene="scene2", n_envs=1), scene=boxy)
    with pytest.raises(UserInputError, match=r"moving obstacles -1: expected a whole number"):
        Sim2D(Sim2DConfig(scene="stage2", n_envs=1, moving_obstacles=-1))
    assert train_main(["ppo-nc", "--moving-obstacles", "99", "--out", "/nonexistent/x"]) == 2
    err = capsys.readouterr().err
    assert "--moving-obstacles 99: expected a whole number of moving obstacles, 0 to 8" in err
