"""A communication range (`python -m cacda_bench.train METHOD --comm-range R`, ours): a nearest neighbour
farther than R m is observed at R m in its own direction, nearer ones as they are; the trainer observes
it so, its policy files record R, and the bench's adapter hands the network the trainer's input for the
same poses (a resume that changes R: test_stage_settings.py); a range that is not > 0 m is refused
by name."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from cacda_bench.errors import UserInputError
from cacda_bench.model.scene import load_scene
from cacda_bench.policies.learned import LearnedPolicy
from cacda_bench.policies.network import ActorCritic
from cacda_bench.task.observation import saturate_neighbor
from cacda_bench.train.__main__ import main as train_main
from cacda_bench.train.sim2d import Sim2D, Sim2DConfig
from tests.test_adapters import bench_obs, scattered


def assert_moved_radially(x: np.ndarray, got: np.ndarray, dist: np.ndarray, kept: np.ndarray) -> None:
    """`got` is `x` (n, 2) moved along each point's own direction to distance `dist`, the points
    `kept` untouched bit for bit, in `x`'s dtype; both kinds of point were drawn."""
    np.testing.assert_allclose(np.hypot(*got.T), dist, rtol=1e-5)
    np.testing.assert_allclose(np.arctan2(got[:, 1], got[:, 0]), np.arctan2(x[:, 1], x[:, 0]), atol=1e-5)
    assert np.array_equal(got[kept], x[kept])
    assert 0.1 < np.mean(kept) < 0.9
    assert got.dtype == x.dtype


def test_saturation_keeps_the_direction_and_caps_only_the_far_neighbours() -> None:
    nb = np.random.default_rng(0).normal(0.0, 6.0, size=(500, 2)).astype(np.float32)
    r, d = 4.0, np.hypot(*nb.T)
    assert_moved_radially(nb, saturate_neighbor(nb, r), np.minimum(d, r), d <= r)
    assert saturate_neighbor(nb, None) is nb


def crl_file(tmp: Path, **fields: object) -> Path:
    """A CRL policy file of a fixed random actor, with `fields` added to (or replacing) its record."""
    torch.manual_seed(4)
    m = ActorCritic(lidar=True, sigma=0.3)
    path = tmp / "crl.pt"
    torch.save({"method": "cacda-crl", "stage": "stage2", "network": m.describe(), "comm": True,
                "actor": m.actor.state_dict(), "samples": 8000, "iteration": 1, **fields}, path)
    return path


def trainer_action(policy: LearnedPolicy, obs: dict[str, np.ndarray]) -> np.ndarray:
    """The policy network's mean action on one trainer environment's observation, as the trainer feeds it."""
    low = np.concatenate([obs["goal"], obs["neighbor"], obs["velocity"]], axis=1)
    with torch.no_grad():
        return policy.model.mean(torch.from_numpy(obs["lidar"]), torch.from_numpy(low)).numpy()


def test_the_adapter_feeds_the_trainers_saturated_neighbour(tmp_path: Path) -> None:
    scene = scattered(load_scene("scene1"), 4)
    full = Sim2D(Sim2DConfig(scene=scene.id, n_envs=1, lidar=True), scene=scene).observation()["neighbor"][0]
    d = np.hypot(*full.T)
    r = float(d.min() + d.max()) / 2  # some neighbours beyond the range, some within
    policy = LearnedPolicy("cacda-crl", crl_file(tmp_path, comm_range=r))
    assert policy.comm_range == r and policy.info["comm_range"] == r
    got = policy.act(bench_obs(scene))
    s2 = Sim2D(Sim2DConfig(scene=scene.id, n_envs=1, lidar=True, comm_range=r), scene=scene)
    t = {k: v[0] for k, v in s2.observation().items()}
    assert (d > r).any() and (d < r).any()
    np.testing.assert_allclose(np.hypot(*t["neighbor"].T), np.minimum(d, r), rtol=1e-5)
    np.testing.assert_allclose(got, trainer_action(policy, t), atol=1e-4)
    # the same file without a range (any file written before the option) sees the neighbour at any distance
    plain = LearnedPolicy("cacda-crl", crl_file(tmp_path, comm_range=None))
    assert plain.comm_range is None
    assert not np.allclose(plain.act(bench_obs(scene)), got, atol=1e-4)


@pytest.mark.parametrize("r", [0.0, -1.0, float("inf"), float("nan")])
def test_a_range_that_is_not_positive_and_finite_is_refused_by_name(
        r: float, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(UserInputError, match="communication range"):
        Sim2D(Sim2DConfig(scene="stage1", n_envs=1, comm_range=r))
    assert train_main(["cacda-crl", "--comm-range", str(r), "--out", "/nonexistent/x"]) == 2
    assert f"--comm-range {r}: expected a range > 0 m" in capsys.readouterr().err
