"""eval's kernels compiled side by side before the trial workers (eval/compiled.py): the entries they
leave in numba's cache are the ones every scene's bench then loads, and eval's stop ends them."""

from __future__ import annotations

import multiprocessing as mp
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cacda_bench.eval import compiled

ROOT = Path(__file__).resolve().parents[1]
# a scene-2 bench's first step, then what numba's cache gave the two kernels
BENCH = """
from cacda_bench.px4 import cascade
from cacda_bench.sensors import raycast
from cacda_bench.eval.runner import make_policy, _dyn_velocities
from cacda_bench.policies import orca
from cacda_bench.sim.bench import Bench
b = Bench("scene2"); b.reset(0); b.sim.advance(1)
s = b.sim
make_policy("nh-orca", b).act(s.positions()[:, :2], s.yaws(), s.velocities()[:, :2], s.body_rates()[:, 2],
                              ~b.arrived, s.dynamic_positions(), _dyn_velocities(b))
for k in (cascade.step, raycast.cast_rings, orca.nh_orca_effective):
    print(k.__name__, sum(k.stats.cache_hits.values()), sum(k.stats.cache_misses.values()))
"""


def test_from_a_cold_cache_the_kernels_compiled_before_the_workers_are_the_benchs(tmp_path: Path) -> None:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "numba")}
    compile_all = ("from cacda_bench.eval.compiled import compile_kernels\n"
                   "compile_kernels(['nh-orca'], lambda: False)")
    subprocess.run([sys.executable, "-c", compile_all], cwd=ROOT, env=env, check=True, timeout=600)
    out = subprocess.run([sys.executable, "-c", BENCH], cwd=ROOT, env=env, check=True, timeout=600,
                         capture_output=True, text=True).stdout.split()
    # each kernel: loaded from the cache, never compiled (no miss)
    assert out == ["step", "1", "0", "cast_rings", "1", "0", "nh_orca_effective", "1", "0"]


def _slow() -> None:
    time.sleep(60)


def test_a_stop_ends_the_compiling_processes_at_once(monkeypatch: pytest.MonkeyPatch) -> None:
    slow = compiled.Kernel("nh-orca", _slow)
    monkeypatch.setattr(compiled, "KERNELS", (slow, slow))
    monkeypatch.setattr(compiled, "_cached", lambda d: False)
    t0 = time.monotonic()
    compiled.compile_kernels(["nh-orca"], lambda: time.monotonic() - t0 > 0.3)
    assert time.monotonic() - t0 < 5.0
    assert not mp.active_children()
