"""eval's kernels compiled side by side before the trial workers (eval/compiled.py): eval's stop ends them.
That the entries they leave in numba's cache are the ones a bench then loads is checked from a cold cache
on an installed wheel (tests/test_packaging.py)."""

from __future__ import annotations

import multiprocessing as mp
import time

import pytest

from cacda_bench.eval import compiled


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
