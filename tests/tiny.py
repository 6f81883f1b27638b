"""Shared setups of the tests of stage-changing trainer options and of experiment scripts: a tiny PPO-NC
training configuration (two environments of 40-step episodes, 400 samples per iteration, one epoch
each), the bench's env flown with and without a reward option, and experiments/ scripts as modules."""

from __future__ import annotations

import dataclasses
import importlib.util
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from cacda_bench.task.reward import RewardConfig
from cacda_bench.train.ppo import PPOConfig
from cacda_bench.train.settings import StageSettings
from cacda_bench.train.trainer import TrainConfig


def load_experiment(rel: str) -> Any:
    """A script under experiments/ (e.g. "train/grad_noise.py") as a module."""
    path = Path(__file__).resolve().parents[1] / "experiments" / rel
    spec = importlib.util.spec_from_file_location(path.stem, path)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


STAGE_FIELDS = frozenset(f.name for f in dataclasses.fields(StageSettings))


def configured(base: TrainConfig, **kw: object) -> TrainConfig:
    """`base` with `kw` replaced, a stage setting's name (train/settings.py) replacing it in the stage."""
    stage = {k: kw.pop(k) for k in list(kw) if k in STAGE_FIELDS}
    return dataclasses.replace(base, stage=dataclasses.replace(base.stage, **stage), **kw)  # type: ignore[arg-type]


def tiny_config(**kw: object) -> TrainConfig:
    base = TrainConfig(method="ppo-nc", budget=800, n_envs=2, checkpoint_every_iter=1, eval_every=0,
                       max_steps=40, stage=StageSettings(t_max=400), ppo=PPOConfig(epochs_pi=1, epochs_v=1))
    return configured(base, **kw)


def bench_collision_terms(reward: RewardConfig, steps: int = 15) -> Iterator[tuple[str, float, float, float]]:
    """Scene 2 on the bench's env flown twice, with the paper's reward and with `reward`, the same actions
    (forward at 1 m/s, turning at 0.2 rad/s): for every UAV and step, (agent, r_c with the paper's reward,
    r_c with `reward`, the UAV's nearest obstacle distance). Checks that the reward leaves the flight
    alone."""
    from cacda_bench import parallel_env
    from cacda_bench.sim.bench import BenchConfig

    cfg = BenchConfig(height_noise_std=0.0)
    off = parallel_env("scene2", config=cfg, max_steps=40)
    on = parallel_env("scene2", config=cfg, max_steps=40, reward=reward)
    off.reset(seed=0)
    on.reset(seed=0)
    for _ in range(steps):
        act = {a: np.array([1.0, 0.2]) for a in off.agents}
        _, _, _, _, info_off = off.step(act)
        _, _, _, _, info_on = on.step(act)
        b = off.bench
        od = b.monitor.obstacle_distances(b.sim.positions()[:, :2], b.sim.dynamic_positions()).min(axis=1)
        for a in act:
            assert np.array_equal(info_on[a]["position"], info_off[a]["position"])
            yield (a, info_off[a]["reward_terms"]["collision"], info_on[a]["reward_terms"]["collision"],
                   float(od[off.possible_agents.index(a)]))


def sim2d_collision_terms(reward: RewardConfig,
                          steps: int = 30) -> Iterator[tuple[tuple[int, int], float, float]]:
    """The 2-D trainer's stage-2 field (2 environments) flown twice, with the paper's reward and with
    `reward`, the same random actions: for every UAV still flying after each step, ((environment, UAV),
    r_c with `reward` minus r_c with the paper's, its nearest obstacle distance). Checks that the reward
    leaves the flight alone."""
    from cacda_bench.train.sim2d import ACTIVE, Sim2D, Sim2DConfig

    base = Sim2DConfig(scene="stage2", n_envs=2, visibility="full", max_steps=100, seed=3)
    off, on = Sim2D(base), Sim2D(dataclasses.replace(base, reward=reward))
    rng = np.random.default_rng(0)
    fs = off.footprints
    for _ in range(steps):
        act = np.stack([rng.uniform(0.5, 1.0, (2, off.N)), rng.uniform(-1, 1, (2, off.N))], axis=-1)
        acted = off.step(act)
        assert np.array_equal(on.step(act), acted)
        assert np.array_equal(on.pos, off.pos)
        d = np.array([[fs.distances(p[None])[0].min() for p in env] for env in off.pos])
        diff = on.terms[:, :, 1] - off.terms[:, :, 1]
        for e, i in zip(*np.nonzero(acted & (off.status == ACTIVE)), strict=True):
            yield (int(e), int(i)), float(diff[e, i]), float(d[e, i])
