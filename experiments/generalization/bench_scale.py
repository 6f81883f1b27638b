"""The bench's cost against UAV count: wall time per simulated second of the full stack (PX4 cascade,
physics, the policy's LiDAR scans, sensors, collision monitor, NH-ORCA deciding) and of bare `mj_step`
on the same compiled model, for a `family:swap` of N UAVs (radius grown with N to keep the spacing).

    python experiments/generalization/bench_scale.py --uavs 6 12 24 48 --seconds 5 --repeats 3 \\
        --out experiments/generalization/scale.md

Each cell is the median over repeats (this machine is noisy; the two are timed alternately in the same
run, so their ratio is the figure to read). Per-UAV columns divide by N: constant means linear cost.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

from cacda_bench.eval.runner import _dyn_velocities
from cacda_bench.model.families import generate, parse
from cacda_bench.policies.orca import NhOrcaPolicy
from cacda_bench.sim.bench import Bench, BenchConfig


def _full(scene, seconds: float) -> float:
    bench = Bench(scene, BenchConfig())
    pol = NhOrcaPolicy(scene, dt=bench.config.timing.policy_dt)
    bench.reset(0)
    sim = bench.sim
    steps = round(seconds / bench.config.timing.policy_dt)
    t0 = time.perf_counter()
    for _ in range(steps):
        act = pol.act(sim.positions()[:, :2], sim.yaws(), sim.velocities()[:, :2], sim.body_rates()[:, 2],
                      ~bench.arrived, sim.dynamic_positions(), _dyn_velocities(bench))
        bench.step(act)
    return (time.perf_counter() - t0) / seconds


def _bare(scene, seconds: float) -> float:
    bench = Bench(scene, BenchConfig())
    bench.reset(0)
    m, d = bench.sim.model, mujoco.MjData(bench.sim.model)
    d.qpos[:] = bench.sim.data.qpos
    d.ctrl[:] = bench.sim.data.ctrl
    steps = round(seconds / m.opt.timestep)
    t0 = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(m, d)
    return (time.perf_counter() - t0) / seconds


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--uavs", type=int, nargs="+", default=[6, 12, 24, 48])
    ap.add_argument("--seconds", type=float, default=5.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    rows = []
    for n in args.uavs:
        name, p = parse(f"family:swap:n={n},radius={max(6.0, 1.6 * n / np.pi):.1f}")
        scene = generate(name, p, 0)
        _full(scene, 0.5)  # compile, warm caches
        full, bare = [], []
        for _ in range(args.repeats):
            full.append(_full(scene, args.seconds))
            bare.append(_bare(scene, args.seconds))
        f, b = statistics.median(full), statistics.median(bare)
        ratios = statistics.median([x / y for x, y in zip(full, bare, strict=True)])
        rows.append((n, f, b, ratios))
        print(f"{n} UAVs: full {f * 1e3:.1f} ms/sim s, bare mj_step {b * 1e3:.1f}, ratio {ratios:.2f}",
              flush=True)
    lines = [f"`python experiments/generalization/bench_scale.py {' '.join(sys.argv[1:])}`", "",
             "| UAVs | full stack, ms per sim s | per UAV | bare mj_step, ms per sim s | per UAV "
             "| full / bare |", "|---|---|---|---|---|---|"]
    for n, f, b, r in rows:
        lines.append(f"| {n} | {f * 1e3:.1f} | {f * 1e3 / n:.2f} | {b * 1e3:.1f} | {b * 1e3 / n:.2f} "
                     f"| {r:.2f} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        args.out.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
