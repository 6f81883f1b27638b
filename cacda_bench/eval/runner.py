"""One trial of one method in one scene on the bench, and many trials in parallel."""

from __future__ import annotations

import dataclasses
import os
import signal
import socket
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cacda_bench.eval.metrics import trial_metrics
from cacda_bench.model.scene import SceneSpec
from cacda_bench.policies.learned import LearnedPolicy
from cacda_bench.policies.orca import ORCA_METHODS, NhOrcaPolicy, orca_policy
from cacda_bench.sim.bench import Bench, BenchConfig, BenchListener

ALL_METHODS = ("cacda-crl", "cacda-drl", "ppo-nc", "nh-orca")  # eval's default: Table 5's four
# every method eval flies: Table 5's and NH-ORCA's tracking-polygon variant
METHODS = (*ALL_METHODS, "nh-orca-tracking")
# set by request_stop (SIGINT/SIGTERM in eval's process, SIGTERM from eval in a worker): the trial
# flying ends at its next policy step with its logs closed, and no further trial starts
STOP: dict[str, Any] = {"flag": False, "signum": None, "parent": None, "board": None, "polled": 0.0,
                        "driver": None}
HOST = socket.gethostname()  # this machine, against a Ray driver's
# a Ray worker asks eval's stop board (a Ray actor, STOP["board"]) at most this often, in wall seconds
BOARD_POLL_S = 0.25


# simulated seconds flown, for eval's progress line: "value" a shared multiprocessing Value the pool's
# workers add to (fork inherits it), "callback" called in process (one worker); both None: not counted
PROGRESS: dict[str, Any] = {"value": None, "callback": None}


def _progress(dt: float) -> None:
    v = PROGRESS["value"]
    if v is not None:
        with v.get_lock():
            v.value += dt
    cb = PROGRESS["callback"]
    if cb is not None:
        cb(dt)


def request_stop(signum: int = signal.SIGINT, frame: object = None) -> None:
    STOP["flag"], STOP["signum"] = True, STOP["signum"] or signum


def worker_init(parent_pid: int) -> None:
    """A pool worker: Ctrl-C is eval's to handle (a terminal sends it to the whole group), SIGTERM from
    eval stops the trial cleanly, and a worker whose eval died (SIGKILL) ends by itself."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, request_stop)  # the pool's own worker stays: none is respawned
    STOP["parent"] = parent_pid


def _orphaned() -> bool:
    """Whether eval is gone: a pool worker's parent changed, or a Ray worker on eval's machine finds
    eval's process no more (STOP["driver"]: (host, pid); a worker on another machine cannot tell)."""
    if STOP["parent"] is not None and os.getppid() != STOP["parent"]:
        return True
    driver = STOP["driver"]
    if driver is None or driver[0] != HOST:
        return False
    try:
        os.kill(driver[1], 0)
    except ProcessLookupError:
        return True
    except PermissionError:  # alive, another user's
        return False
    return False


def _stopping() -> bool:
    """Whether a stop was requested: by a signal in this process, or, in a Ray worker, on eval's stop
    board (asked at most every BOARD_POLL_S of wall time)."""
    board = STOP["board"]
    if not STOP["flag"] and board is not None and time.monotonic() - STOP["polled"] >= BOARD_POLL_S:
        import ray

        STOP["polled"] = time.monotonic()
        try:
            STOP["flag"] = bool(ray.get(board.is_set.remote(), timeout=BOARD_POLL_S))
        except ray.exceptions.GetTimeoutError:  # a busy machine: asked again at the next poll
            pass
        except ray.exceptions.RayError:  # the board is gone with eval: stop
            STOP["flag"] = True
    return bool(STOP["flag"])


@dataclass(frozen=True)
class TrialSpec:
    # the parsed file, as data: eval's workers (local or Ray) never look a scene up by name; a name
    # (scripts) is looked up where the trial runs
    scene: SceneSpec | str
    method: str
    seed: int
    index: int
    log_dir: str | None = None  # where logs go; None: no logging
    log: tuple[str, ...] = ()  # "mcap", "rerun"
    rerun_mode: str = "save"  # save, or connect (to rerun_url: eval's one viewer for all workers)
    log_full_scans: bool = False  # every 25 ms scan (1025 beams) instead of the policy's 10 Hz
    policy_path: str | None = None  # a learned method's policy file; None: the shipped one
    rerun_url: str | None = None  # the viewer's gRPC proxy (rerun_mode connect)


@dataclass
class TrialOutcome:
    spec: TrialSpec
    metrics: dict
    tracks: np.ndarray  # (T, n, 2) at 10 Hz
    dyn_tracks: np.ndarray  # (T, k, 2)
    events: list[dict]
    interrupted: bool = False  # stopped before its end (request_stop): not a result, its logs closed


def make_policy(method: str, bench: Bench, path: str | None = None) -> NhOrcaPolicy | LearnedPolicy:
    if method in ORCA_METHODS:
        return orca_policy(method, bench.scene, dt=bench.config.timing.policy_dt)
    return LearnedPolicy(method, Path(path) if path else None)


def _sinks(spec: TrialSpec, bench: Bench) -> list[BenchListener]:
    sinks: list[BenchListener] = []
    if not spec.log or spec.log_dir is None:
        return sinks
    base = Path(spec.log_dir) / f"{spec.method}_{spec.index:03d}"
    if "mcap" in spec.log:
        from cacda_bench.record.mcap_sink import McapSink

        p = base.with_suffix(".mcap")
        p.unlink(missing_ok=True)
        sinks.append(McapSink(p, full_scans=spec.log_full_scans, metadata=trial_metadata(spec, bench)))
    if "rerun" in spec.log:
        from cacda_bench.record.rerun_sink import RerunSink

        sinks.append(RerunSink(base.with_suffix(".rrd"), spec.rerun_mode,
                               recording_id=f"{bench.scene.id}/{spec.method}/{spec.index}",
                               full_scans=spec.log_full_scans, url=spec.rerun_url))
    bench.listeners.extend(sinks)
    return sinks


def trial_metadata(spec: TrialSpec, bench: Bench) -> dict[str, str]:
    """What a trial's log records about it: method, trial, seed, the scene and the policy file flown."""
    import hashlib

    meta = {"method": spec.method, "trial": str(spec.index), "seed": str(spec.seed), "scene": bench.scene.id,
            "scene_file": str(bench.scene.path)}
    if bench.scene.path.is_file():
        meta["scene_sha256"] = hashlib.sha256(bench.scene.path.read_bytes()).hexdigest()
    if spec.method not in ORCA_METHODS:
        from cacda_bench.policies.learned import default_checkpoint

        f = Path(spec.policy_path) if spec.policy_path else default_checkpoint(spec.method)
        meta["policy_file"], meta["policy_sha256"] = str(f), hashlib.sha256(f.read_bytes()).hexdigest()
    return meta


def run_trial(spec: TrialSpec, config: BenchConfig | None = None,
              policy: NhOrcaPolicy | LearnedPolicy | None = None) -> TrialOutcome:
    """Fly one trial; `policy` (else the method's, from make_policy) decides for every UAV."""
    cfg = config or BenchConfig()
    if _stopping():  # stopping: start nothing
        return TrialOutcome(spec, {}, np.zeros((0, 0, 2)), np.zeros((0, 0, 2)), [], interrupted=True)
    if spec.log and spec.log_full_scans:  # per-scan noise keeps the flight unchanged
        cfg = dataclasses.replace(cfg, full_scan_rate=True)
    bench = Bench(spec.scene, cfg)
    policy = policy or make_policy(spec.method, bench, spec.policy_path)
    sinks = _sinks(spec, bench)
    bench.reset(spec.seed)
    sim = bench.sim
    interrupted = False
    while not bench.done():
        if _orphaned():  # eval is gone (SIGKILL): end quietly, nobody reads the result
            os._exit(0)
        if _stopping():
            interrupted = True
            break
        active = ~bench.arrived
        if isinstance(policy, NhOrcaPolicy):
            act = policy.act(sim.positions()[:, :2], sim.yaws(), sim.velocities()[:, :2],
                             sim.body_rates()[:, 2], active, sim.dynamic_positions(), _dyn_velocities(bench))
        else:
            assert isinstance(policy, LearnedPolicy)
            act = policy.act([bench.observation(i) for i in range(bench.n)])
        t_before = bench.time
        bench.step(act)
        _progress(bench.time - t_before)
    times, tracks = bench.tracks()
    rate = bench.config.monitor_hz
    counts = bench.monitor.counts()
    m = trial_metrics(tracks, rate, bench.arrival_times, bench.starts, bench.goals,
                      counts["uav_uav"], counts["uav_obstacle"],
                      counts["contact_uav"] + counts["contact_world"], bench.monitor.min_separation)
    metrics = dataclasses.asdict(m)
    n_static = len(bench.scene.obstacles)  # events name dynamic obstacles after the static ones
    metrics["uav_static_obstacle"] = sum(e.kind == "uav_obstacle" and e.other < n_static
                                         for e in bench.monitor.events)
    if isinstance(policy, NhOrcaPolicy):  # the planner's own record: infeasible LPs, clipped commands
        metrics.update(policy.stats)
    step = round(rate / 10.0)
    events = [dataclasses.asdict(e) for e in bench.monitor.events]
    dyn = np.array(bench.dyn_track)[::step]
    for sink in sinks:
        sink.finish(bench, dataclasses.asdict(m))
    return TrialOutcome(spec, metrics, tracks[::step, :, :2], dyn, events, interrupted)


def _dyn_velocities(bench: Bench) -> np.ndarray:
    t = bench.time
    return np.array([d.velocity(t) for d in bench.scene.dynamic_obstacles]).reshape(-1, 2)


def _run_for_pool(args: tuple[TrialSpec, BenchConfig]) -> TrialOutcome:
    return run_trial(*args)


class StopBoard:
    """eval's stop request as a Ray actor (`ray.remote(StopBoard)`): set once by eval on SIGINT/SIGTERM,
    read by the Ray workers' trials, which then end at their next policy step with their logs closed
    (the local pool's workers get SIGTERM instead)."""

    def __init__(self) -> None:
        self._set = False

    def set(self) -> None:
        self._set = True

    def is_set(self) -> bool:
        return self._set


def _run_for_ray(args: tuple[TrialSpec, BenchConfig], board: Any, driver: tuple[str, int]) -> TrialOutcome:
    """A trial in a Ray worker: Ctrl-C, which a terminal sends to every process of the group, is eval's
    to handle (it sets the board); eval's process `driver` (host, pid) gone, the worker ends at once; the
    worker's own state is restored for its next task."""
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    STOP.update(flag=False, signum=None, board=board, polled=0.0, driver=driver)
    try:
        return run_trial(*args)
    finally:
        STOP.update(flag=False, board=None, driver=None)
        signal.signal(signal.SIGINT, previous)
