"""The bench feeds a learned policy what the trainer fed it: for the same poses, the bench's
eq.-5 observation (LiDAR stack, goal, neighbour, velocity) equals the 2-D trainer's, and the
adapter hands the network exactly the trainer's input."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from cacda_bench.errors import UserInputError
from cacda_bench.model.geometry import FootprintSet
from cacda_bench.model.scene import SceneSpec, UavSpec, load_scene
from cacda_bench.policies.learned import LearnedPolicy
from cacda_bench.policies.network import ActorCritic
from cacda_bench.sensors.lidar import LidarConfig
from cacda_bench.sensors.positioning import PositioningConfig
from cacda_bench.sim.bench import Bench, BenchConfig
from cacda_bench.train.sim2d import Sim2D, Sim2DConfig

# noise-free sensing: the trainer's observation has none
EXACT = BenchConfig(lidar=LidarConfig(noise_std=0.0), positioning=PositioningConfig(white_std=0.0),
                    height_noise_std=0.0)


def scattered(scene: SceneSpec, seed: int) -> SceneSpec:
    """The scene with its UAVs moved to random poses clear of obstacles and of each other."""
    rng = np.random.default_rng(seed)
    ref = Sim2D(Sim2DConfig(scene=scene.id, n_envs=1, lidar=False), scene=scene)
    lo, hi = ref.starts.min(axis=0) * 0.6, ref.starts.max(axis=0) * 0.6
    placed: list[np.ndarray] = []
    uavs = []
    fs = FootprintSet([o.shape for o in scene.obstacles]) if scene.obstacles else None
    for u in scene.uavs:
        while True:
            p = rng.uniform(lo, hi)
            clear_obs = fs is None or fs.distances(p[None]).min() > 1.0
            if clear_obs and all(np.hypot(*(p - q)) > 1.5 for q in placed):
                break
        placed.append(p)
        yaw = float(rng.uniform(-math.pi, math.pi))
        uavs.append(UavSpec(start=(float(p[0]), float(p[1])), goal=u.goal, yaw=yaw))
    return dataclasses.replace(scene, uavs=tuple(uavs))


def trainer_obs(scene: SceneSpec, comm: bool = True) -> dict[str, np.ndarray]:
    s2 = Sim2D(Sim2DConfig(scene=scene.id, n_envs=1, lidar=True, comm=comm), scene=scene)
    return {k: v[0] for k, v in s2.observation().items()}


def bench_obs(scene: SceneSpec) -> list[dict[str, np.ndarray]]:
    bench = Bench(scene, EXACT)
    return [bench.observation(i) for i in range(bench.n)]


CASES = [("stage1", None), ("stage2", None), ("scene1", None), ("stage1", 1), ("stage2", 2), ("stage2", 3),
         ("scene1", 4)]


@pytest.mark.parametrize(("name", "seed"), CASES)
def test_bench_observation_equals_the_trainers(name: str, seed: int | None) -> None:
    scene = load_scene(name)
    if seed is not None:
        scene = scattered(scene, seed)
    want = trainer_obs(scene)
    got = bench_obs(scene)
    for i, o in enumerate(got):
        assert o["lidar"].shape == want["lidar"][i].shape == (3, 512)
        np.testing.assert_allclose(o["lidar"], want["lidar"][i], atol=1e-5, err_msg=f"uav {i} lidar")
        np.testing.assert_allclose(o["goal"], want["goal"][i], atol=1e-4, err_msg=f"uav {i} goal")
        np.testing.assert_allclose(o["neighbor"], want["neighbor"][i], atol=1e-4, err_msg=f"uav {i} neighbor")
        np.testing.assert_allclose(o["velocity"], want["velocity"][i], atol=1e-3, err_msg=f"uav {i} velocity")
    if seed is not None:  # the scattered poses do see obstacles or UAVs
        assert sum(int((o["lidar"] < 5.0).sum()) for o in got) > 0


def _policy_file(tmp: Path, method: str, comm: bool) -> Path:
    torch.manual_seed(3)
    m = ActorCritic(lidar=True, sigma=0.3)
    path = tmp / f"{method}.pt"
    torch.save({"method": method, "stage": "stage2", "network": m.describe(), "comm": comm,
                "actor": m.actor.state_dict(), "samples": 8000, "iteration": 1}, path)
    return path


@pytest.mark.parametrize(("method", "comm"), [("cacda-crl", True), ("ppo-nc", False)])
def test_the_adapter_feeds_the_trainers_network_input(tmp_path: Path, method: str, comm: bool) -> None:
    scene = scattered(load_scene("stage2"), 5)
    policy = LearnedPolicy(method, _policy_file(tmp_path, method, comm))
    got = policy.act(bench_obs(scene))
    t = trainer_obs(scene, comm=comm)
    low = np.concatenate([t["goal"], t["neighbor"], t["velocity"]], axis=1)
    with torch.no_grad():
        want = policy.model.mean(torch.from_numpy(t["lidar"]), torch.from_numpy(low)).numpy()
    np.testing.assert_allclose(got, want, atol=1e-4)
    if not comm:
        assert not np.any(t["neighbor"])


def test_an_untrained_network_is_refused(tmp_path: Path) -> None:
    path = _policy_file(tmp_path, "cacda-crl", True)
    ck = torch.load(path, weights_only=False)
    ck["samples"] = 0
    torch.save(ck, path)
    with pytest.raises(UserInputError, match="untrained"):
        LearnedPolicy("cacda-crl", path)
