"""Which jerk did the paper measure? Candidate definitions computed on the same flights, each set
beside Table 5's Jerk column (its scale and its ordering are the only evidence: the paper gives no
definition, §4.1 only says "the average jerk is used to evaluate the smoothness of the trajectories").

    python experiments/table5/jerk_definition.py --trials 4 [--out experiments/table5/jerk_definition.md]

Per flight and UAV, up to its arrival (or the end): the ground-truth track at the bench's 50 Hz
monitor rate, resampled to R in {50, 20, 10, 5} Hz, third backward differences, the magnitude's
mean over samples and UAVs; 3-D (`3d@R`) and horizontal (`xy@R`); and `cmd@10`, the second
difference of the commanded world-frame velocity v (cos h, sin h) at the 10 Hz policy rate.
Scenes 1-2, the four methods (their shipped policies; NH-ORCA with its defaults), seeds 0..N-1.
"""

from __future__ import annotations

import argparse
import sys
from multiprocessing import Pool
from pathlib import Path

import numpy as np

from cacda_bench.eval.metrics import jerk_series
from cacda_bench.eval.runner import _dyn_velocities, make_policy
from cacda_bench.model.scene import load_scene
from cacda_bench.policies.orca import NhOrcaPolicy
from cacda_bench.sim.bench import Bench, BenchConfig

PAPER = {"scene1": {"nh-orca": 5.58, "ppo-nc": 3.02, "cacda-drl": 3.76, "cacda-crl": 3.11},
         "scene2": {"nh-orca": 8.59, "ppo-nc": 2.37, "cacda-drl": 2.68, "cacda-crl": 2.09}}
METHODS = ("nh-orca", "ppo-nc", "cacda-drl", "cacda-crl")
RATES = (50, 20, 10, 5)


def _fly(job: tuple[str, str, int]) -> dict[str, float]:
    scene_name, method, seed = job
    import torch

    torch.set_num_threads(1)
    bench = Bench(load_scene(scene_name), BenchConfig())
    pol = make_policy(method, bench)
    bench.reset(seed)
    sim = bench.sim
    cmds = []
    while not bench.done():
        active = ~bench.arrived
        if isinstance(pol, NhOrcaPolicy):
            act = pol.act(sim.positions()[:, :2], sim.yaws(), sim.velocities()[:, :2], sim.body_rates()[:, 2],
                          active, sim.dynamic_positions(), _dyn_velocities(bench))
        else:
            act = pol.act([bench.observation(i) for i in range(bench.n)])
        h = sim.yaws()
        a = np.where(bench.arrived[:, None], 0.0, act)
        cmds.append(np.stack([a[:, 0] * np.cos(h), a[:, 0] * np.sin(h)], 1))
        bench.step(act)
    _, tracks = bench.tracks()  # (T, n, 3) at 50 Hz from t = 0
    hz = bench.config.monitor_hz
    cmd = np.array(cmds)  # (S, n, 2) at 10 Hz
    out: dict[str, list[np.ndarray]] = {}
    for i in range(bench.n):
        t_end = bench.arrival_times[i] if np.isfinite(bench.arrival_times[i]) else bench.time
        end = min(len(tracks), round(float(t_end) * hz) + 1)
        for r in RATES:
            tr = tracks[:end:round(hz / r), i]
            if len(tr) >= 4:
                out.setdefault(f"3d@{r}", []).append(jerk_series(tr, r))
                out.setdefault(f"xy@{r}", []).append(jerk_series(tr[:, :2], r))
        c = cmd[:min(len(cmd), round(float(t_end) * 10) + 1), i]
        if len(c) >= 3:
            out.setdefault("cmd@10", []).append(np.linalg.norm(c[2:] - 2 * c[1:-1] + c[:-2], axis=1) / 0.1**2)
    return {"scene": scene_name, "method": method,
            **{k: float(np.mean(np.concatenate(v))) for k, v in out.items()}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=4)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    jobs = [(s, m, k) for s in PAPER for m in METHODS for k in range(args.trials)]
    with Pool(args.workers) as pool:
        rows = pool.map(_fly, jobs, chunksize=1)
    keys = [f"{d}@{r}" for d in ("3d", "xy") for r in RATES] + ["cmd@10"]
    lines = [f"`python experiments/table5/jerk_definition.py {' '.join(sys.argv[1:])}`", "",
             "Mean over trials, m/s³. `NH-ORCA / learned`: NH-ORCA's jerk over the learned methods' mean "
             "(the "
             "paper: 1.8 in scene 1, 3.8 in scene 2); `rank ok`: NH-ORCA above every learned method.", "",
             "| scene | definition | " + " | ".join(METHODS) + " | NH-ORCA / learned | rank ok |",
             "|---|---|" + "---|" * len(METHODS) + "---|---|"]
    for s in PAPER:
        p = PAPER[s]
        lines.append(f"| {s} | paper | " + " | ".join(f"{p[m]:.2f}" for m in METHODS)
                     + f" | {p['nh-orca'] / np.mean([p[m] for m in METHODS[1:]]):.2f} | yes |")
        for k in keys:
            v = {m: float(np.mean([r[k] for r in rows if r["scene"] == s and r["method"] == m]))
                 for m in METHODS}
            ratio = v["nh-orca"] / np.mean([v[m] for m in METHODS[1:]])
            ok = all(v["nh-orca"] > v[m] for m in METHODS[1:])
            lines.append(f"| {s} | {k} | " + " | ".join(f"{v[m]:.2f}" for m in METHODS)
                         + f" | {ratio:.2f} | {'yes' if ok else 'no'} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        args.out.write_text(text)


if __name__ == "__main__":
    main()
