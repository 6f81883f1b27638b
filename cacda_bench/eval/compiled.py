"""The bench's large compiled kernels, compiled side by side before eval's trial workers start.

On a fresh install numba compiles its kernels at their first call and caches them on disk. Left to
the trial workers, every worker compiles the same kernels one after the other: the PX4 cascade's
`step`, the LiDAR caster's `cast_rings` and NH-ORCA's `nh_orca_effective` take most of it.
`compile_kernels` compiles them in one process each, at once (the cascade and the caster on a
one-UAV hover scene, NH-ORCA on scene 2's layout: the same argument types as every scene's, so the
same cache entries); the workers forked afterwards load them from the cache. With a warm cache each
kernel is loaded by the workers as before, and no process starts.
"""

from __future__ import annotations

import multiprocessing as mp
import signal
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np


def _cascade() -> None:
    from cacda_bench.sim.world import Sim

    Sim("hover").advance(1)


def _caster() -> None:
    from cacda_bench.sensors.lidar import Lidar, LidarConfig
    from cacda_bench.sim.world import Sim

    sim = Sim("hover")
    Lidar(sim.model, sim.vehicle, sim.n, LidarConfig()).raw(sim.data)


def _nh_orca() -> None:
    from cacda_bench.model.scene import load_scene
    from cacda_bench.policies.orca import NhOrcaPolicy

    scene = load_scene("scene2")
    n, k = len(scene.uavs), len(scene.dynamic_obstacles)
    pos = np.array([u.start for u in scene.uavs], dtype=float)
    NhOrcaPolicy(scene).act(pos, np.zeros(n), np.zeros((n, 2)), np.zeros(n), np.ones(n, dtype=bool),
                            np.zeros((k, 2)), np.zeros((k, 2)))


def _dispatchers() -> dict[str, Any]:
    from cacda_bench.policies import orca
    from cacda_bench.px4 import cascade
    from cacda_bench.sensors import raycast

    return {"caster": raycast.cast_rings, "cascade": cascade.step, "nh-orca": orca.nh_orca_effective}


@dataclass(frozen=True)
class Kernel:
    name: str  # its key in _dispatchers()
    compile: Callable[[], None]
    only_for: str | None = None  # the method that needs it; None: every run


# the longest to compile first
KERNELS: tuple[Kernel, ...] = (Kernel("caster", _caster), Kernel("cascade", _cascade),
                               Kernel("nh-orca", _nh_orca, only_for="nh-orca"))


def _cached(dispatcher: Any) -> bool:
    """Whether numba's on-disk cache already holds `dispatcher` (its index file exists)."""
    try:
        return Path(dispatcher._cache._cache_file._index_path).is_file()
    except AttributeError:  # another numba's internals: compile to be sure
        return False


def _compile(kernel: Callable[[], None]) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is eval's: it ends these processes
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    kernel()


def compile_kernels(methods: Iterable[str], stopping: Callable[[], bool]) -> None:
    """Compile the kernels a run of `methods` needs that numba's cache does not hold yet, one forked
    process each, at once; they are ended as soon as `stopping()` says eval is stopping. A process that
    fails leaves its kernel to the trial workers, which compile it as before."""
    ctx = mp.get_context("fork")
    wanted, dispatchers = set(methods), _dispatchers()
    procs = [ctx.Process(target=_compile, args=(k.compile,), daemon=True) for k in KERNELS
             if (k.only_for is None or k.only_for in wanted) and not _cached(dispatchers[k.name])]
    for p in procs:
        p.start()
    while any(p.is_alive() for p in procs):
        if stopping():
            for p in procs:
                p.terminate()
        for p in procs:
            p.join(0.1)
