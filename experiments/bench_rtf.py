"""Real-time factor of the full stack vs. bare `mj_step` of the same model, 1 and 6 UAVs.

    taskset -c 0 python experiments/bench_rtf.py            # writes experiments/rtf/results.{json,md}

Three loops per UAV count, each timed `--repeats` times over `--seconds` of sim time (medians):
- bare: `mujoco.mj_step` of the composed scene with the rotors' hover thrust held in ctrl;
- cascade: `Sim.advance`, i.e. the compiled PX4 cascade + rotor plant + `mj_step` per step;
- offboard: the cascade plus the paper's offboard path at 10 Hz (height PID, MAVROS message,
  PX4's receiver), as `parallel_env` runs it.
Speed is reported as ratios measured in the same run (our step ÷ bare step) and as real-time factor.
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
from cacda_bench.offboard.height_pid import HeightPid
from cacda_bench.offboard.mavros import body_velocity_setpoint
from cacda_bench.sim.world import Sim

OUT = Path(__file__).resolve().parent / "rtf"


def time_bare(sim: Sim, steps: int) -> float:
    m = sim.model
    d = mujoco.MjData(m)
    d.qpos[:] = sim.data.qpos
    d.ctrl[:] = sim.vehicle.mass * GRAVITY / 4.0
    t = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(m, d)
    return time.perf_counter() - t


def time_cascade(sim: Sim, steps: int) -> float:
    sim.reset()
    t = time.perf_counter()
    sim.advance(steps)
    return time.perf_counter() - t


def time_offboard(sim: Sim, steps: int) -> float:
    sim.reset()
    pids = [HeightPid() for _ in range(sim.n)]
    rng = np.random.default_rng(0)
    off = sim.timing.offboard_steps
    dt_off = off * sim.timing.physics_dt
    t = time.perf_counter()
    for _ in range(steps // off):
        z = sim.positions()[:, 2] + rng.normal(0.0, 0.1, sim.n)
        for i in range(sim.n):
            vz = pids[i].update(sim.scene.altitude, z[i], dt_off)
            sim.send(i, body_velocity_setpoint(0.5, 0.0, vz, 0.1, target_system=i + 1))
        sim.advance(off)
    return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=20.0, help="sim seconds per timing")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    rows = []
    for scene in ("hover", "hover6"):
        sim = Sim(scene)
        steps = round(args.seconds / sim.timing.physics_dt)
        time_cascade(sim, 100)  # compile / warm caches
        res: dict[str, list[float]] = {"bare": [], "cascade": [], "offboard": []}
        for _ in range(args.repeats):  # interleaved, so machine noise hits all three alike
            res["bare"].append(time_bare(sim, steps))
            res["cascade"].append(time_cascade(sim, steps))
            res["offboard"].append(time_offboard(sim, steps))
        med = {k: statistics.median(v) for k, v in res.items()}
        row = {
            "scene": scene,
            "uavs": sim.n,
            "sim_seconds": args.seconds,
            "bare_us_per_step": 1e6 * med["bare"] / steps,
            "cascade_us_per_step": 1e6 * med["cascade"] / steps,
            "offboard_us_per_step": 1e6 * med["offboard"] / steps,
            "cascade_over_bare": med["cascade"] / med["bare"],
            "offboard_over_bare": med["offboard"] / med["bare"],
            "rtf_bare": args.seconds / med["bare"],
            "rtf_cascade": args.seconds / med["cascade"],
            "rtf_offboard": args.seconds / med["offboard"],
        }
        rows.append(row)
        print(json.dumps(row))
    args.out.mkdir(parents=True, exist_ok=True)
    meta = {
        "command": "taskset -c 0 python experiments/bench_rtf.py "
                   f"--seconds {args.seconds:g} --repeats {args.repeats}",
        "affinity": sorted(os.sched_getaffinity(0)),
        "python": platform.python_version(),
        "mujoco": mujoco.__version__,
        "machine": platform.machine(),
        "timing": {"physics_dt": sim.timing.physics_dt, "rate_hz": sim.timing.rate_hz,
                   "position_hz": sim.timing.position_hz, "offboard_hz": sim.timing.offboard_hz},
        "statistic": f"median of {args.repeats} interleaved repeats",
    }
    (args.out / "results.json").write_text(json.dumps({"config": meta, "rows": rows}, indent=2) + "\n")
    lines = [
        "# Real-time factor: full stack vs. bare mj_step (same model, same run)",
        "",
        f"Command: `{meta['command']}`; {meta['statistic']}; CPU affinity {meta['affinity']}.",
        "",
        "| UAVs | bare µs/step | cascade µs/step | cascade ÷ bare | RTF cascade | "
        "offboard µs/step | offboard ÷ bare | RTF offboard |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['uavs']} | {r['bare_us_per_step']:.1f} | {r['cascade_us_per_step']:.1f} | "
            f"{r['cascade_over_bare']:.2f} | {r['rtf_cascade']:.0f}x | {r['offboard_us_per_step']:.1f} | "
            f"{r['offboard_over_bare']:.2f} | {r['rtf_offboard']:.0f}x |")
    (args.out / "results.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
