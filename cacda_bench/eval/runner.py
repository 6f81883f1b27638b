"""One trial of one method in one scene on the bench, and many trials in parallel."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from cacda_bench.eval.metrics import trial_metrics
from cacda_bench.policies.learned import LearnedPolicy
from cacda_bench.policies.orca import NhOrcaPolicy
from cacda_bench.sim.bench import Bench, BenchConfig

ALL_METHODS = ("cacda-crl", "cacda-drl", "ppo-nc", "nh-orca")


@dataclass(frozen=True)
class TrialSpec:
    scene: str
    method: str
    seed: int
    index: int


@dataclass
class TrialOutcome:
    spec: TrialSpec
    metrics: dict
    tracks: np.ndarray  # (T, n, 2) at 10 Hz
    dyn_tracks: np.ndarray  # (T, k, 2)
    events: list[dict]


def make_policy(method: str, bench: Bench) -> NhOrcaPolicy | LearnedPolicy:
    if method == "nh-orca":
        return NhOrcaPolicy(bench.scene, dt=bench.config.timing.policy_dt)
    return LearnedPolicy(method)


def run_trial(spec: TrialSpec, config: BenchConfig | None = None) -> TrialOutcome:
    bench = Bench(spec.scene, config or BenchConfig())
    policy = make_policy(spec.method, bench)
    bench.reset(spec.seed)
    sim = bench.sim
    while not bench.done():
        active = ~bench.arrived
        if spec.method == "nh-orca":
            yaw = sim.yaws()
            speed = sim.velocities()[:, :2]
            assert isinstance(policy, NhOrcaPolicy)
            act = policy.act(sim.positions()[:, :2], yaw, speed, active,
                             sim.dynamic_positions(), _dyn_velocities(bench))
        else:
            assert isinstance(policy, LearnedPolicy)
            act = policy.act([bench.observation(i) for i in range(bench.n)])
        bench.step(act)
    times, tracks = bench.tracks()
    rate = bench.config.monitor_hz
    counts = bench.monitor.counts()
    m = trial_metrics(tracks, rate, bench.arrival_times, bench.starts, bench.goals,
                      counts["uav_uav"], counts["uav_obstacle"],
                      counts["contact_uav"] + counts["contact_world"], bench.monitor.min_separation)
    step = round(rate / 10.0)
    events = [dataclasses.asdict(e) for e in bench.monitor.events]
    dyn = np.array(bench.dyn_track)[::step]
    return TrialOutcome(spec, dataclasses.asdict(m), tracks[::step], dyn, events)


def _dyn_velocities(bench: Bench) -> np.ndarray:
    t = bench.time
    return np.array([d.velocity(t) for d in bench.scene.dynamic_obstacles]).reshape(-1, 2)


def _run_for_pool(args: tuple[TrialSpec, BenchConfig]) -> TrialOutcome:
    return run_trial(*args)
