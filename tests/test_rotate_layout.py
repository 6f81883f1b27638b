"""A turned training layout (`python -m cacda_bench.train METHOD --rotate-layout`): every reset turns
the starts, goals and start headings about the origin by a random angle while the obstacles stay.
The egocentric task is unchanged where the scene has no obstacles, the turn is rigid and fresh per
reset, and the draws resume exactly (a resume that turns its layout starts a new stage:
test_stage_settings.py)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from cacda_bench.train.settings import StageSettings
from cacda_bench.train.sim2d import Sim2D, Sim2DConfig
from cacda_bench.train.trainer import TrainConfig, Trainer


def _obs(sim: Sim2D) -> dict[str, np.ndarray]:
    return sim.observation()


@pytest.mark.parametrize("motion", ["unicycle", "world_lag"])
def test_without_obstacles_a_turned_crossing_is_the_same_task_for_every_uav(motion: str) -> None:
    base = Sim2DConfig(scene="stage1", n_envs=2, lidar=True, motion=motion, max_steps=50)
    a, b = Sim2D(base), Sim2D(dataclasses.replace(base, rotate=True))
    assert not np.allclose(a.pos, b.pos)  # b is turned
    rng = np.random.default_rng(3)
    for _ in range(30):
        oa, ob = _obs(a), _obs(b)
        for k, v in oa.items():
            if k == "neighbor":  # Table 3's ring has equidistant neighbours: rounding picks either
                v, w = np.linalg.norm(v, axis=-1), np.linalg.norm(ob[k], axis=-1)
            else:
                w = ob[k]
            np.testing.assert_allclose(w, v, atol=1e-6, err_msg=k)
        act = rng.uniform([0.0, -1.0], [1.0, 1.0], (2, a.N, 2))
        a.step(act)
        b.step(act)
    np.testing.assert_array_equal(a.status, b.status)


def test_the_turn_is_rigid_fresh_at_every_reset_and_leaves_the_obstacles() -> None:
    sim = Sim2D(Sim2DConfig(scene="stage2", n_envs=3, rotate=True))
    fixed = Sim2D(Sim2DConfig(scene="stage2", n_envs=1))
    np.testing.assert_array_equal(sim.circ, fixed.circ)
    np.testing.assert_array_equal(sim.verts, fixed.verts)
    angles = []
    for e in [0, 1, 2, 0, 0]:
        if len(angles) >= 3:
            sim.reset_env(e)
        th = sim.yaw[e] - sim.start_yaw  # one angle for every UAV of the environment
        np.testing.assert_allclose(th, th[0], atol=1e-12)
        c, s = math.cos(th[0]), math.sin(th[0])
        rot = np.array([[c, -s], [s, c]])
        np.testing.assert_allclose(sim.pos[e], sim.starts @ rot.T, atol=1e-9)
        np.testing.assert_allclose(sim.env_goals[e], sim.goals @ rot.T, atol=1e-9)
        angles.append(th[0] % (2 * math.pi))
    assert len({round(x, 9) for x in angles}) == 5


def test_the_turns_resume_exactly() -> None:
    cfg = Sim2DConfig(scene="stage2", n_envs=2, rotate=True, seed=4)
    a = Sim2D(cfg)
    a.reset_env(0)
    state = a.state_dict()
    b = Sim2D(cfg)
    b.load_state_dict(state)
    for sim in (a, b):
        sim.reset_env(1)
    np.testing.assert_array_equal(a.pos, b.pos)
    np.testing.assert_array_equal(a.yaw, b.yaw)


def test_a_new_run_turns_only_its_obstacle_stage() -> None:
    t = Trainer(TrainConfig(method="cacda-crl", budget=800, stage=StageSettings(rotate=True)), Path("unused"))
    assert [(s.name, s.rotate) for s in t.stages] == [("stage1", False), ("stage2", True)]
    assert not t.sim.config.rotate
