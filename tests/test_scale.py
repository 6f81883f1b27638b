"""Scale randomization of an obstacle-free training crossing (Sim2DConfig(scale=(lo, hi)),
`python -m cacda_bench.train cacda-crl --stage1-scale LO HI`): what each reset draws, what the
UAVs are rewarded and observed against, exact resume, and the refusals."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from cacda_bench.errors import UserInputError
from cacda_bench.policies.files import read_checkpoint
from cacda_bench.train.__main__ import main as train_main
from cacda_bench.train.ppo import PPOConfig
from cacda_bench.train.settings import StageSettings
from cacda_bench.train.sim2d import ACTIVE, ARRIVED, Sim2D, Sim2DConfig
from cacda_bench.train.trainer import CHECKPOINT, TrainConfig, Trainer


def _factors(sim: Sim2D) -> np.ndarray:
    """Each environment's scale as the ratio of its goals to the scene's (one factor per env)."""
    k = np.linalg.norm(sim.env_goals, axis=2) / np.linalg.norm(sim.goals, axis=1)
    np.testing.assert_allclose(k, k[:, :1].repeat(sim.N, axis=1), rtol=1e-12)
    return k[:, 0]


def test_each_reset_scales_starts_and_goals_by_one_factor_in_the_range() -> None:
    sim = Sim2D(Sim2DConfig(scene="stage1", n_envs=8, lidar=False, scale=(0.4, 1.0)))
    k = _factors(sim)
    assert np.all((k >= 0.4) & (k <= 1.0)) and np.ptp(k) > 0.1  # envs differ
    np.testing.assert_allclose(sim.pos, k[:, None, None] * sim.starts[None], rtol=1e-12)
    np.testing.assert_allclose(sim.env_goals, k[:, None, None] * sim.goals[None], rtol=1e-12)
    np.testing.assert_allclose(sim.prev_dist, np.linalg.norm(sim.pos - sim.env_goals, axis=2), rtol=1e-12)
    # the observed goal (body frame) is the scaled one
    obs = sim.observation()
    np.testing.assert_allclose(np.linalg.norm(obs["goal"], axis=2),
                               np.linalg.norm(sim.env_goals - sim.pos, axis=2), rtol=1e-5)
    sim.reset_env(3)
    assert _factors(sim)[3] != k[3]  # a new draw per reset
    np.testing.assert_array_equal(_factors(sim)[:3], k[:3])


def test_fixed_scale_flies_table_3s_scene_and_draws_nothing() -> None:
    sim = Sim2D(Sim2DConfig(scene="stage1", n_envs=3, lidar=False))
    state = sim.scale_rng.bit_generator.state
    sim.reset_env(1)
    assert sim.scale_rng.bit_generator.state == state
    np.testing.assert_array_equal(sim.env_goals, np.broadcast_to(sim.goals, sim.env_goals.shape))
    np.testing.assert_array_equal(sim.pos, np.broadcast_to(sim.starts, sim.pos.shape))


def test_a_uav_arrives_at_its_scaled_goal_not_at_the_scenes() -> None:
    sim = Sim2D(Sim2DConfig(scene="stage1", n_envs=2, lidar=False, scale=(0.5, 0.6)))
    sim.pos[0, 0] = sim.env_goals[0, 0]
    sim.pos[1, 0] = sim.goals[0]  # Table 3's goal, outside every scaled scene
    sim.step(np.zeros((2, sim.N, 2)))
    assert sim.status[0, 0] == ARRIVED and sim.status[1, 0] == ACTIVE


def test_bad_ranges_and_obstacle_scenes_are_refused_by_name() -> None:
    with pytest.raises(UserInputError, match=r"scale 1.0 0.5: expected 0 < LO <= HI"):
        Sim2D(Sim2DConfig(scene="stage1", n_envs=1, scale=(1.0, 0.5)))
    with pytest.raises(UserInputError, match="stage2_v1 has obstacles"):
        Sim2D(Sim2DConfig(scene="stage2", n_envs=1, scale=(0.5, 1.0)))


def _cfg(**kw: object) -> TrainConfig:
    return TrainConfig(method="cacda-crl", n_envs=2, checkpoint_every_iter=1, eval_every=0, max_steps=60,
                       stage=StageSettings(t_max=400), ppo=PPOConfig(epochs_pi=2, epochs_v=2),
                       **kw)  # type: ignore[arg-type]


def test_a_scaled_stage_1_run_records_its_scale_and_resumes_exactly(tmp_path: Path) -> None:
    cfg = _cfg(budget=6000, stage1_scale=(0.3, 1.0))  # stage 1 only: 3000 samples, 8 iterations
    a = Trainer(cfg, tmp_path / "a")
    a.run(max_iterations=6)
    b = Trainer(cfg, tmp_path / "b")
    b.run(max_iterations=3)
    b2 = Trainer(cfg, tmp_path / "b")
    b2.load(tmp_path / "b" / CHECKPOINT)
    b2.run(max_iterations=3)
    assert (a.iteration, a.samples) == (b2.iteration, b2.samples)
    sa, sb = a.model.state_dict(), b2.model.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    np.testing.assert_array_equal(a.sim.env_goals, b2.sim.env_goals)
    assert a.sim.config.scale == (0.3, 1.0)
    stages = json.loads((tmp_path / "a" / "config.json").read_text())["stages"]
    assert [s["scale"] for s in stages] == [[0.3, 1.0], [1.0, 1.0]]  # stage 2 is the paper's
    a.run(max_iterations=3)  # into stage 2, which writes stage 1's policy file
    assert a.stage_idx == 1 and a.sim.config.scale == (1.0, 1.0)
    assert read_checkpoint(tmp_path / "a" / "policy_stage1.pt")["scale"] == [0.3, 1.0]
    with pytest.raises(UserInputError, match=r"--stage1-scale 0.5 1.0 differs from the run's 0.3 1.0"):
        Trainer(dataclasses.replace(cfg, stage1_scale=(0.5, 1.0)), tmp_path / "b").load(
            tmp_path / "b" / CHECKPOINT)


def test_the_cli_refuses_a_bad_scale_and_methods_without_stage_1(tmp_path: Path,
                                                                capsys: pytest.CaptureFixture[str]) -> None:
    assert train_main(["cacda-crl", "--stage1-scale", "0", "1", "--out", str(tmp_path / "x")]) == 2
    assert "--stage1-scale 0.0 1.0: expected 0 < LO <= HI" in capsys.readouterr().err
    assert train_main(["cacda-drl", "--stage1-scale", "0.5", "1", "--out", str(tmp_path / "y")]) == 2
    assert "cacda-drl has no stage 1" in capsys.readouterr().err
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()
