"""A goal floor (`python -m cacda_bench.train METHOD --goal-floor F`, ours): a goal nearer than F m is
observed at F m in its own direction, farther ones as they are; only the observation changes (the UAVs
fly, arrive and are rewarded by their true distances); the trainer observes it so, its policy files
record F, and the bench's adapter hands the network the trainer's input for the same poses (a
resume that changes F: test_stage_settings.py); a floor that is negative or not finite is refused by
name."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from cacda_bench.errors import UserInputError
from cacda_bench.model.scene import SceneSpec, UavSpec, load_scene
from cacda_bench.policies.learned import LearnedPolicy
from cacda_bench.task.observation import floor_goal
from cacda_bench.train.__main__ import main as train_main
from cacda_bench.train.sim2d import Sim2D, Sim2DConfig
from tests.test_adapters import bench_obs, scattered
from tests.test_comm_range import assert_moved_radially, crl_file, trainer_action


def test_the_floor_keeps_the_direction_and_moves_out_only_the_near_goals() -> None:
    goal = np.random.default_rng(0).normal(0.0, 3.0, size=(500, 2)).astype(np.float32)
    f, d = 3.0, np.hypot(*goal.T)
    assert_moved_radially(goal, floor_goal(goal, f), np.maximum(d, f), d >= f)
    assert floor_goal(goal, 0.0) is goal
    at = np.zeros((1, 2), np.float32)  # a goal at the UAV has no direction: it stays where it is
    assert np.array_equal(floor_goal(at, f), at)


def near_goals(scene: SceneSpec, seed: int) -> SceneSpec:
    """The scene with each UAV's goal 0.6-6 m from its start, at a random bearing."""
    rng = np.random.default_rng(seed)
    uavs = []
    for u in scene.uavs:
        r, a = float(rng.uniform(0.6, 6.0)), float(rng.uniform(-math.pi, math.pi))
        goal = (u.start[0] + r * math.cos(a), u.start[1] + r * math.sin(a))
        uavs.append(UavSpec(start=u.start, goal=goal, yaw=u.yaw))
    return dataclasses.replace(scene, uavs=tuple(uavs))


def test_the_adapter_feeds_the_trainers_floored_goal(tmp_path: Path) -> None:
    scene = near_goals(scattered(load_scene("scene1"), 4), 1)
    plain = Sim2D(Sim2DConfig(scene=scene.id, n_envs=1, lidar=True), scene=scene).observation()["goal"][0]
    d = np.hypot(*plain.T)
    f = 3.0
    assert (d < f).any() and (d > f).any()  # some goals within the floor, some beyond
    policy = LearnedPolicy("cacda-crl", crl_file(tmp_path, goal_floor=f))
    assert policy.goal_floor == f and policy.info["goal_floor"] == f
    got = policy.act(bench_obs(scene))
    s2 = Sim2D(Sim2DConfig(scene=scene.id, n_envs=1, lidar=True, goal_floor=f), scene=scene)
    t = {k: v[0] for k, v in s2.observation().items()}
    np.testing.assert_allclose(np.hypot(*t["goal"].T), np.maximum(d, f), rtol=1e-5)
    np.testing.assert_allclose(got, trainer_action(policy, t), atol=1e-4)
    # the same file without a floor (every file written before the option existed) sees the goal as it is
    unfloored = LearnedPolicy("cacda-crl", crl_file(tmp_path))
    assert unfloored.goal_floor == 0.0
    assert not np.allclose(unfloored.act(bench_obs(scene)), got, atol=1e-4)


def test_the_floor_changes_what_the_uavs_see_not_how_they_fly_or_arrive() -> None:
    scene = near_goals(load_scene("scene1"), 2)
    sims = [Sim2D(Sim2DConfig(scene=scene.id, n_envs=2, lidar=True, goal_floor=f, max_steps=60,
                              seed=3), scene=scene) for f in (0.0, 3.0)]
    rng = np.random.default_rng(5)
    for _ in range(60):
        act = np.stack([rng.uniform(0.0, 1.0, (2, sims[0].N)), rng.uniform(-1.0, 1.0, (2, sims[0].N))], -1)
        for s in sims:
            s.step(act.copy())
        np.testing.assert_array_equal(sims[0].terms, sims[1].terms)  # every reward term, every step
    np.testing.assert_array_equal(sims[0].pos, sims[1].pos)
    np.testing.assert_array_equal(sims[0].status, sims[1].status)
    g0, g1 = (s.observation()["goal"] for s in sims)
    assert not np.array_equal(g0, g1)


@pytest.mark.parametrize("f", [-1.0, float("inf"), float("nan")])
def test_a_floor_that_is_negative_or_not_finite_is_refused_by_name(
        f: float, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(UserInputError, match="goal floor"):
        Sim2D(Sim2DConfig(scene="stage1", n_envs=1, goal_floor=f))
    assert train_main(["cacda-crl", "--goal-floor", str(f), "--out", "/nonexistent/x"]) == 2
    assert f"--goal-floor {f}: expected a distance >= 0 m (0: off)" in capsys.readouterr().err
