"""The 2-D trainer's ring visibility model (Sim2DConfig(visibility="ring")) against its geometry,
the bench's statistics it was fitted to, and the trainer's resume and stage rules."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from cacda_bench.errors import UserInputError
from cacda_bench.model.builder import uav_prefix
from cacda_bench.policies.files import read_checkpoint
from cacda_bench.sim.world import Sim
from cacda_bench.train.ppo import PPOConfig
from cacda_bench.train.settings import StageSettings
from cacda_bench.train.sim2d import _RING_FILE, G, RingModel, Sim2D, Sim2DConfig, _squares, cast
from cacda_bench.train.trainer import CHECKPOINT, TrainConfig, Trainer
from tests.tiny import configured

POSES = np.array([[3.5, 2.0, 0.3], [4.8, 2.6, -1.0], [-2.0, -3.0, 2.0], [-2.5, -1.6, 0.5],
                  [7.0, -1.0, -2.5], [0.0, 3.2, 1.2], [12.0, 0.0, 0.0], [-12.0, 0.0, 3.0],
                  [0.0, -12.0, 1.0], [5.0, -5.5, 0.0], [-5.0, 5.0, -0.7], [0.5, -7.0, 2.2]])


def _scans(sim: Sim2D, poses: np.ndarray, zs: np.ndarray | None, slope: tuple[float, float] = (0.0, 0.0),
           ring: RingModel | None = None) -> np.ndarray:
    rm = ring or sim.config.ring
    sq = np.empty((len(poses), 4, 2))
    _squares(poses[:, :2].copy(), poses[:, 2].copy(), sq)
    out = np.empty((len(poses), len(sim.angles)))
    for i in range(len(poses)):
        buf = np.empty(len(sim.angles))
        if zs is None:
            cast(poses[i, 0], poses[i, 1], poses[i, 2], sim.angles, 5.0, sim.kind, sim.circ, sim.verts,
                 sim.start, sim.bound, sq, i, buf)
        else:
            cast(poses[i, 0], poses[i, 1], poses[i, 2], sim.angles, 5.0, sim.kind, sim.circ, sim.verts,
                 sim.start, sim.bound, sq, i, buf, zs, zs[i] + rm.ring_height, slope[0], slope[1],
                 rm.hull_half_height)
        out[i] = buf
    return out


def test_the_ring_model_is_the_bench_vehicles_geometry() -> None:
    sim = Sim("hover")
    rm = RingModel.measured()
    assert rm.ring_height == pytest.approx(float(sim.vehicle.spec().site("lidar_mount").pos[2]))
    assert rm.hull_half_height == pytest.approx(float(sim.model.geom(f"{uav_prefix(0)}hull").size[2]))
    d = json.loads(_RING_FILE.read_text())
    assert rm.phi1 == d["altitude"]["ar2"]["phi1"]  # the shipped measurement, not the fallback


def test_level_rings_at_one_altitude_see_what_full_visibility_sees() -> None:
    """The ring plane (0.03 m above the centre) lies inside every hull (±0.055 m) at equal heights."""
    sim = Sim2D(Sim2DConfig(scene="stage2", n_envs=1, visibility="ring"))
    full = _scans(sim, POSES, None)
    np.testing.assert_array_equal(_scans(sim, POSES, np.zeros(len(POSES))), full)
    assert (full < 5.0).sum() > 300


def test_a_uav_outside_the_ring_plane_is_not_seen_and_obstacles_still_are() -> None:
    sim = Sim2D(Sim2DConfig(scene="stage2", n_envs=1, visibility="ring"))
    rm = sim.config.ring
    full = _scans(sim, POSES, None)
    no_uavs = np.empty_like(full)  # each caster with the other squares far away: obstacles only
    for i in range(len(POSES)):
        no_uavs[i] = _scans(sim, np.vstack([POSES[i], POSES[np.arange(len(POSES)) != i] + [1e6, 1e6, 0]]),
                            None)[0]
    uav_beams = full < no_uavs - 1e-9
    assert uav_beams.sum() > 20
    top, bottom = rm.ring_height + rm.hull_half_height, rm.ring_height - rm.hull_half_height
    for h, seen in ((top - 0.005, True), (top + 0.005, False), (bottom + 0.005, True),
                    (bottom - 0.005, False)):
        # every other UAV h above the caster, one caster at a time: seen while its hull spans the ring
        for i in range(len(POSES)):
            zs = np.full(len(POSES), h)
            zs[i] = 0.0
            got = _scans(sim, POSES, zs)[i]
            np.testing.assert_array_equal(got, full[i] if seen else no_uavs[i])


def test_a_tilted_ring_misses_a_uav_far_along_its_slope_and_sees_it_near() -> None:
    sim = Sim2D(Sim2DConfig(scene="stage1", n_envs=1, visibility="ring"))
    rm = sim.config.ring
    ahead = int(np.argmin(np.abs(sim.angles)))  # the beam along the heading
    # nose down by n: the ring's height at range t is ring_height - n t
    n = 0.05
    for face, seen in ((0.5, True), (2.0, False)):
        poses = np.array([[0.0, 0.0, 0.0], [face + 0.235, 0.0, 0.0]])
        poses += [40.0, 40.0, 0.0]  # away from stage 1's obstacles
        got = _scans(sim, poses, np.zeros(2), slope=(n, 0.0))[0, ahead]
        assert bool(got == pytest.approx(face, abs=1e-9)) == seen, (face, got)
        assert seen is (abs(rm.ring_height - n * face) <= rm.hull_half_height)
    # tilted sideways (rolling) the beam ahead stays level
    poses = np.array([[40.0, 40.0, 0.0], [42.235, 40.0, 0.0]])
    assert _scans(sim, poses, np.zeros(2), slope=(0.0, n))[0, ahead] == pytest.approx(2.0, abs=1e-9)


def test_the_ring_tilts_with_the_2d_acceleration_and_velocity() -> None:
    rm = dataclasses.replace(RingModel.measured(), tilt_noise=0.0)
    sim = Sim2D(Sim2DConfig(scene="stage1", n_envs=1, lidar=False, motion="world_lag", visibility="ring",
                            ring=rm))
    sim.pos[0] = sim.starts + 1000.0 * np.arange(sim.N)[:, None]
    act = np.zeros((1, sim.N, 2))
    act[..., 0], act[..., 1] = 0.9, 0.5
    for _ in range(6):
        before = sim.vxy.copy()
        sim.step(act)
        a = (sim.vxy - before) / sim.config.dt
        np.testing.assert_allclose(sim.slope, (rm.alpha * a + rm.beta * sim.vxy) / G, atol=1e-12)
    assert np.all(np.hypot(*sim.slope[0].T) > 0.01)  # accelerating along a turn: tilted


def test_the_altitude_process_reproduces_the_bench_statistics_it_was_fitted_to() -> None:
    d = json.loads(_RING_FILE.read_text())["altitude"]
    sim = Sim2D(Sim2DConfig(scene="stage2", n_envs=8, lidar=False, visibility="ring", seed=3))
    z = []
    for _ in range(1500):
        sim.step(np.zeros((sim.E, sim.N, 2)))
        z.append(sim.alt.ravel().copy())
    x = np.array(z)[100:]  # (T, E*N), started from the stationary law anyway
    x = x - x.mean(axis=0)
    var = float(np.mean(x * x))
    assert math.sqrt(var) == pytest.approx(d["std_m"], rel=0.1)
    for lag in (2, 5, 10):
        rho = float(np.mean(x[lag:] * x[:-lag])) / var
        assert rho == pytest.approx(d["autocorrelation"][str(lag)]["measured"], abs=0.08), lag
    std, _ = sim.config.ring.stationary()
    assert std == pytest.approx(d["std_m"], rel=0.05)


def test_unknown_visibility_model_is_refused_by_name() -> None:
    with pytest.raises(UserInputError, match="visibility model 'xray'"):
        Sim2D(Sim2DConfig(scene="stage1", n_envs=1, visibility="xray"))


def _cfg(**kw: object) -> TrainConfig:
    # short episodes (60 steps) keep the in-loop model selection cheap
    base = TrainConfig(method="cacda-drl", budget=800, n_envs=2, checkpoint_every_iter=1, eval_every=2,
                       max_steps=60, stage=StageSettings(t_max=400), ppo=PPOConfig(epochs_pi=3, epochs_v=4))
    return configured(base, **kw)


def test_a_ring_run_resumes_exactly(tmp_path: Path) -> None:
    cfg = _cfg(budget=2000, visibility="ring", motion="world_lag")
    a = Trainer(cfg, tmp_path / "a")
    a.run()
    b = Trainer(cfg, tmp_path / "b")
    b.run(max_iterations=a.iteration // 2)
    b2 = Trainer(cfg, tmp_path / "b")
    b2.load(tmp_path / "b" / CHECKPOINT)
    b2.run()
    assert (a.iteration, a.samples) == (b2.iteration, b2.samples)
    sa, sb = a.model.state_dict(), b2.model.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    np.testing.assert_array_equal(a.sim.alt, b2.sim.alt)
    assert read_checkpoint(tmp_path / "a" / "policy.pt")["visibility"] == "ring"


def test_resume_with_the_ring_model_trains_the_rest_as_a_new_stage(tmp_path: Path) -> None:
    out = tmp_path / "run"
    cfg = _cfg(budget=800)
    Trainer(cfg, out).run()
    t0 = Trainer(cfg, out)
    t0.load(out / CHECKPOINT)
    done = t0.samples
    with pytest.raises(UserInputError, match=r"--visibility ring differs from the run's full"):
        Trainer(configured(cfg, visibility="ring"), out).load(out / CHECKPOINT)
    both = configured(cfg, budget=1600, visibility="ring", motion="world_lag")
    t = Trainer(both, out)
    t.load(out / CHECKPOINT)
    assert [(s.name, s.motion, s.visibility, s.budget) for s in t.stages] == [
        ("stage2", "unicycle", "full", done), ("stage2_world_lag_ring", "world_lag", "ring", 1600 - done)]
    t.run()
    assert t.sim.config.visibility == "ring"
    ck = read_checkpoint(out / "policy.pt")
    assert (ck["stage"], ck["visibility"]) == ("stage2_world_lag_ring", "ring")
    assert read_checkpoint(out / "policy_stage2.pt")["visibility"] == "full"
