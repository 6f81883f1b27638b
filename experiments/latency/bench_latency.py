"""Decision latency of each method, as in the paper's Table 6: pre-processing and network
inference, per UAV and for the 6 UAVs of a scene batched, many repetitions, median and p99.

    python experiments/latency/bench_latency.py [--reps 10000] [--threads 1]
        -> experiments/latency/results.json, results.md

Pre-processing: one raw 1025-beam UST-05LX frame -> readings (misses read 5 m) -> 512 decimated
beams pushed into the 3-frame stack; goal into the body frame; the nearest neighbour among the
broadcast positions, into the body frame (PPO-NC skips it); the network's input tensors.
Inference: the shipped actor's mean action (torch, inference mode). Total: pre-processing, then
the bench's own adapter (`LearnedPolicy.act`: the observations' input assembly, the policy's
recorded neighbour range and goal floor, the network), as eval flies it. NH-ORCA: its whole decision
for 6 UAVs (neighbours, the LP, the non-holonomic tracking) from the same poses.
The learned networks are the shipped policies (experiments/train/shipped.json's runs, each run's
selected.pt, as eval loads them); a missing one is an error, not a stand-in.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np
import torch

from cacda_bench.errors import UserInputError
from cacda_bench.model.scene import load_scene
from cacda_bench.policies.learned import METHODS, LearnedPolicy
from cacda_bench.policies.orca import NhOrcaPolicy
from cacda_bench.sensors.lidar import DECIMATION, RAW_BEAMS

HERE = Path(__file__).resolve().parent
PAPER_MS = {"FastPlanner": 65.2, "PPO-NC": 11.6, "CACDA-CRL": 12.3}  # Table 6 (Xavier NX; FastPlanner i7)


def preprocess(raw: np.ndarray, stack: np.ndarray, own: np.ndarray, yaw: np.ndarray, goals: np.ndarray,
               broadcast: np.ndarray, vel: np.ndarray, comm: bool) -> tuple[torch.Tensor, torch.Tensor]:
    """n UAVs: raw (n, 1025) distances (-1: miss) -> the network's (n, 3, 512) and (n, 6) inputs."""
    r = np.where((raw < 0.0) | (raw > 5.0), 5.0, raw)[:, DECIMATION].astype(np.float32)
    stack[:, :-1] = stack[:, 1:]
    stack[:, -1] = r
    c, s = np.cos(yaw), np.sin(yaw)
    g = goals - own
    goal = np.stack([c * g[:, 0] + s * g[:, 1], -s * g[:, 0] + c * g[:, 1]], axis=1)
    if comm:
        rel = broadcast[None, :, :] - own[:, None, :]
        d = np.hypot(rel[..., 0], rel[..., 1])
        d[d < 1e-9] = np.inf  # itself
        near = rel[np.arange(len(own)), np.argmin(d, axis=1)]
        nb = np.stack([c * near[:, 0] + s * near[:, 1], -s * near[:, 0] + c * near[:, 1]], axis=1)
    else:
        nb = np.zeros_like(goal)
    low = np.concatenate([goal, nb, vel], axis=1).astype(np.float32)
    return torch.from_numpy(stack.copy()), torch.from_numpy(low)


def _time(fn, reps: int) -> dict[str, float]:
    for _ in range(min(200, reps // 10 + 1)):
        fn()
    t = np.empty(reps)
    for k in range(reps):
        t0 = time.perf_counter_ns()
        fn()
        t[k] = time.perf_counter_ns() - t0
    ms = t / 1e6
    return {"median_ms": float(np.median(ms)), "p99_ms": float(np.percentile(ms, 99)),
            "mean_ms": float(ms.mean())}


def measure(pol: LearnedPolicy, own: np.ndarray, yaw: np.ndarray, goals: np.ndarray,
            raw: np.ndarray, vel: np.ndarray, broadcast: np.ndarray, reps: int) -> dict[str, dict]:
    stack = np.full((len(own), 3, 512), 5.0, np.float32)
    comm = pol.comm  # PPO-NC's pre-processing skips the neighbour search
    lid, low = preprocess(raw, stack, own, yaw, goals, broadcast, vel, comm)

    def pre() -> None:
        preprocess(raw, stack, own, yaw, goals, broadcast, vel, comm)

    def infer() -> None:
        with torch.inference_mode():
            pol.model.mean(lid, low)

    def total() -> None:
        a, b = preprocess(raw, stack, own, yaw, goals, broadcast, vel, comm)
        pol.act([{"lidar": a[i].numpy(), "goal": b[i, 0:2].numpy(), "neighbor": b[i, 2:4].numpy(),
                  "velocity": b[i, 4:6].numpy()} for i in range(len(own))])

    return {"preprocessing": _time(pre, reps), "inference": _time(infer, reps), "total": _time(total, reps)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reps", type=int, default=10000)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", type=Path, default=HERE)
    args = ap.parse_args(argv)
    if args.reps < 10:
        print(f"error: --reps must be >= 10, got {args.reps}", file=sys.stderr)
        return 2
    torch.set_num_threads(args.threads)
    scene = load_scene("scene2")
    rng = np.random.default_rng(0)
    n = scene.n_uavs
    own_all = np.array([u.start for u in scene.uavs], dtype=float)
    yaw_all = np.array([u.yaw for u in scene.uavs])
    goals_all = np.array([u.goal for u in scene.uavs], dtype=float)
    raw_all = np.where(rng.random((n, RAW_BEAMS)) < 0.5, -1.0, rng.uniform(0.1, 5.5, (n, RAW_BEAMS)))
    vel_all = rng.uniform(0.0, 1.0, (n, 2))
    results: dict[str, dict] = {}
    for method in METHODS:
        try:
            pol = LearnedPolicy(method)
        except UserInputError as exc:
            print(f"error: {exc}", file=sys.stderr)
            return 2
        row: dict[str, object] = {"policy": pol.info}
        for label, k in (("per_uav", 1), ("batched_6", n)):
            row[label] = measure(pol, own_all[:k], yaw_all[:k], goals_all[:k], raw_all[:k],
                                 vel_all[:k], own_all, args.reps)
        results[method] = row
    orca = NhOrcaPolicy(scene, dt=0.1)
    heading = yaw_all.copy()
    speed = np.stack([np.cos(heading), np.sin(heading)], axis=1) * 0.5
    active = np.ones(n, dtype=bool)
    dyn_p = np.array([d.start for d in scene.dynamic_obstacles], dtype=float).reshape(-1, 2)
    dyn_v = np.array([d.velocity(0.0) for d in scene.dynamic_obstacles], dtype=float).reshape(-1, 2)
    results["nh-orca"] = {"batched_6": {"total": _time(
        lambda: orca.act(own_all, heading, speed, np.zeros(n), active, dyn_p, dyn_v), args.reps)}}
    meta = {"command": "python experiments/latency/bench_latency.py " + " ".join(argv or sys.argv[1:]),
            "reps": args.reps, "threads": args.threads, "torch": torch.__version__,
            "cpu": platform.processor() or platform.machine(), "python": platform.python_version(),
            "paper_table6_ms": PAPER_MS}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps({"config": meta, "results": results}, indent=2) + "\n")
    (args.out / "results.md").write_text(table(meta, results))
    print(table(meta, results))
    return 0


def table(meta: dict, res: dict) -> str:
    def f(d: dict) -> str:
        return f"{d['median_ms']:.3f} / {d['p99_ms']:.3f}"

    lines = ["# Decision latency (Table 6's components), median / p99 in ms", "",
             f"`{meta['command'].strip()}`: {meta['reps']} repetitions, torch {meta['torch']} on "
             f"{meta['threads']} CPU thread(s) of this machine ({meta['cpu']}).", "",
             "| Method | UAVs | Pre-processing | Network inference | Total | Paper's total (Table 6) |",
             "|---|---|---|---|---|---|"]
    paper = {"cacda-crl": "12.3 (2.1 + 10.3), Xavier NX", "cacda-drl": "not reported (CRL's network)",
             "ppo-nc": "11.6 (1.6 + 10.0), Xavier NX"}
    for m in METHODS:
        for label, k in (("per_uav", "1"), ("batched_6", "6")):
            r = res[m][label]
            lines.append(f"| {m} | {k} | {f(r['preprocessing'])} | {f(r['inference'])} | {f(r['total'])} "
                         f"| {paper[m] if k == '1' else '–'} |")
    lines.append(f"| nh-orca | 6 | – | – | {f(res['nh-orca']['batched_6']['total'])} | not reported |")
    lines.append("| FastPlanner | 1 | – | – | – | 65.2 (14.6 + mapping 49.2 + 1.4), i7-8700 + RTX2080 |")
    per_uav = res["cacda-crl"]["per_uav"]["total"]["median_ms"]
    pol = {m: res[m]["policy"] for m in METHODS}
    files = "; ".join(f"{m} `{p['path']}` (sha256 {p['sha256'][:12]}, "
                      f"iteration {(p.get('selected') or {}).get('iteration')})" for m, p in pol.items())
    lines += ["", f"Networks timed (the shipped files eval flies): {files}.", "",
              "Total is the pre-processing and the bench's adapter (`LearnedPolicy.act`: input assembly and "
              "the network), as eval calls it: it exceeds the two columns' sum by that input assembly.",
              "CACDA-DRL has CACDA-CRL's network and processing (the paper times one of them; we time both).",
              "PPO-NC flies the same network with the neighbour input zeroed, so its inference costs the "
              "same; its pre-processing skips the neighbour search.",
              f"Rate: {1000 / per_uav:.0f} Hz per UAV (the paper: {1000 / 12.3:.0f} Hz)."]
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    raise SystemExit(main())
