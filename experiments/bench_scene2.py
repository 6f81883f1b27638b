"""Full-stack real-time factor of scene 2 (6 UAVs, LiDAR, cascade, communication), one core.

    taskset -c 0 python experiments/bench_scene2.py        # writes experiments/scene2_rtf/

Timed in the same run, interleaved, medians of `--repeats` (each over `--seconds` of sim time,
UAVs flying [0.8 m/s, 0.2 rad/s] so the LiDAR sees obstacles and each other):
- bare physics: `mj_step` of the same model with the hover thrust held in ctrl;
- bare ray casting: the 6 x 1025 beams of one scan, times 40 scans per sim second, by the
  compiled caster the bench uses (`sensors/raycast.py`) and by MuJoCo's batched `mj_multiRay`;
- bench, LiDAR at scan rate: `Bench(full_scan_rate=True)`: every 25 ms scan cast (1025 beams);
- bench, policy scans: `Bench()` default: only the scans the policy consumes (10 Hz, 512 beams).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

import mujoco
import numpy as np

from cacda_bench.model.builder import GRAVITY
from cacda_bench.sim.bench import Bench, BenchConfig

OUT = Path(__file__).resolve().parent / "scene2_rtf"
ACTION = (0.8, 0.2)


def run_bench(b: Bench, seconds: float) -> float:
    b.reset(0)
    act = np.tile(ACTION, (b.n, 1))
    steps = round(seconds / b.config.timing.policy_dt)
    t = time.perf_counter()
    for _ in range(steps):
        b.step(act)
    return time.perf_counter() - t


def bare_physics(b: Bench, seconds: float) -> float:
    m = b.sim.model
    d = mujoco.MjData(m)
    d.qpos[:] = b.sim.data.qpos
    d.ctrl[:] = b.sim.vehicle.mass * GRAVITY / 4.0
    n = round(seconds / b.config.timing.physics_dt)
    t = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d)
    return time.perf_counter() - t


def bare_rays(b: Bench, seconds: float, multiray: bool = False) -> float:
    mujoco.mj_kinematics(b.sim.model, b.sim.data)
    scans = round(seconds / b.config.lidar.scan_period)
    cast = b.lidar.raw_multiray if multiray else b.lidar.raw
    t = time.perf_counter()
    for _ in range(scans):
        cast(b.sim.data)
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    full = Bench("scene2", BenchConfig(full_scan_rate=True))
    policy = Bench("scene2")
    run_bench(full, 1.0)
    run_bench(policy, 1.0)
    # the bare rays are cast at one pose 5 s into the flight, where the rings see obstacles and
    # each other
    rays = Bench("scene2")
    run_bench(rays, 5.0)
    res: dict[str, list[float]] = {"bare_physics": [], "bare_rays": [], "bare_rays_multiray": [],
                                   "full_scan_rate": [], "policy_scans": []}
    for _ in range(args.repeats):
        res["bare_physics"].append(bare_physics(policy, args.seconds))
        res["bare_rays"].append(bare_rays(rays, args.seconds))
        res["bare_rays_multiray"].append(bare_rays(rays, args.seconds, multiray=True))
        res["full_scan_rate"].append(run_bench(full, args.seconds))
        res["policy_scans"].append(run_bench(policy, args.seconds))
    med = {k: statistics.median(v) for k, v in res.items()}
    rtf = {k: args.seconds / v for k, v in med.items()}
    row = {
        "sim_seconds": args.seconds,
        "wall_s_median": med,
        "real_time_factor": rtf,
        "full_over_bare_physics": med["full_scan_rate"] / med["bare_physics"],
        "rays_share_of_full": med["bare_rays"] / med["full_scan_rate"],
    }
    print(json.dumps(row, indent=2))
    meta = {
        "command": f"taskset -c 0 python experiments/bench_scene2.py --seconds {args.seconds:g} "
                   f"--repeats {args.repeats}",
        "affinity": sorted(os.sched_getaffinity(0)),
        "mujoco": mujoco.__version__,
        "python": platform.python_version(),
        "statistic": f"median of {args.repeats} interleaved repeats",
        "actions": ACTION,
        "scene": full.scene.id,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps({"config": meta, "result": row}, indent=2) + "\n")
    lines = [
        "# Scene 2 full-stack real-time factor (6 UAVs, one core)",
        "",
        f"Command: `{meta['command']}`; {meta['statistic']}; CPU affinity {meta['affinity']}.",
        "",
        "| loop | wall s per sim s | real-time factor |",
        "|---|---|---|",
    ]
    names = {"bare_physics": "bare mj_step (same model)",
             "bare_rays": "bare ray casting, 40 scans x 6 x 1025 beams (compiled caster, as the bench)",
             "bare_rays_multiray": "bare ray casting, the same by mj_multiRay",
             "full_scan_rate": "bench, LiDAR at scan rate (40 Hz, 1025 beams)",
             "policy_scans": "bench, policy scans only (10 Hz, 512 beams)"}
    for k, name in names.items():
        lines.append(f"| {name} | {med[k] / args.seconds:.4f} | {rtf[k]:.1f}x |")
    lines.append("")
    lines.append(f"Ray casting is {100 * row['rays_share_of_full']:.0f} % of the scan-rate loop.")
    (args.out / "results.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
