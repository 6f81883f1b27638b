"""The transfer gap: does a shipped policy do on the bench what it did in the 2-D trainer?

    python experiments/transfer_gap/compare.py [--trials 4] [--scenes scene1 stage2]
        -> experiments/transfer_gap/results.json, results.md

For each learned method and scene, the share of UAVs that reach their goal without a collision
(eq. 9, R_s = 0.5 m) and the share that collide, with the mean action: once in the trainer's
2-D simulator (deterministic; a collision ends a UAV's episode there) and over --trials seeded
trials on the bench (MuJoCo, the PX4 cascade, sensor and height noise; UAVs fly on after a
collision, so "arrived clean" counts UAVs that arrived with no event). The default scenes are scene 1
and the training scene stage 2; since 2026-12-17 the trainer also moves scenes 2-3's cylinders, so
`--scenes scene2 scene3` fly too (obstacle_hits.py attributes their events per obstacle).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch

from cacda_bench.policies.learned import METHODS, LearnedPolicy, shipped_policies
from cacda_bench.sim.bench import Bench
from cacda_bench.train.trainer import evaluate_policy

HERE = Path(__file__).resolve().parent


def bench_rates(method: str, scene: str, trials: int) -> dict[str, float]:
    from cacda_bench.eval.runner import make_policy

    clean = collided = total = 0
    for seed in range(trials):
        bench = Bench(scene)
        policy = make_policy(method, bench)
        assert isinstance(policy, LearnedPolicy)
        bench.reset(seed)
        while not bench.done():
            bench.step(policy.act([bench.observation(i) for i in range(bench.n)]))
        for i in range(bench.n):
            hit = bench.monitor.involved(i) > 0
            collided += hit
            clean += bool(bench.arrived[i]) and not hit
        total += bench.n
    return {"arrived_clean": clean / total, "collided": collided / total, "uav_trials": total}


def trainer_rates(policy: LearnedPolicy, scene: str) -> dict[str, float | None]:
    r = evaluate_policy(policy.model, scene, lidar=True, comm=policy.comm, comm_range=policy.comm_range,
                        n_envs=1, deterministic=True)
    return {"arrived_clean": r["success_rate"], "collided": r["collision_rate"], "uav_trials": None}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=4)
    ap.add_argument("--scenes", nargs="+", default=["scene1", "stage2"])
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    res: dict[str, dict] = {}
    for m, pol in shipped_policies(METHODS, None, log=lambda msg: print(msg, file=sys.stderr)).items():
        res[m] = {"policy": pol.info}
        for s in args.scenes:
            res[m][s] = {"trainer": trainer_rates(pol, s), "bench": bench_rates(m, s, args.trials)}
    cmd = "python experiments/transfer_gap/compare.py " + " ".join(argv if argv is not None else sys.argv[1:])
    (HERE / "results.json").write_text(json.dumps({"command": cmd.strip(), "results": res}, indent=2) + "\n")
    lines = ["# Transfer gap: the same policies in the 2-D trainer and on the bench", "",
             f"`{cmd.strip()}`. Mean action. Trainer: one deterministic episode per UAV; bench: "
             f"{args.trials} seeded trials.", "",
             "| method | scene | arrived clean, trainer | arrived clean, bench | collided, trainer "
             "| collided, bench |",
             "|---|---|---|---|---|---|"]
    for m, r in res.items():
        for s in args.scenes:
            t, b = r[s]["trainer"], r[s]["bench"]
            lines.append(f"| {m} | {s} | {100 * t['arrived_clean']:.0f} % | {100 * b['arrived_clean']:.0f} % "
                         f"| {100 * t['collided']:.0f} % | {100 * b['collided']:.0f} % |")
    lines += ["", "Policies: " + "; ".join(f"{m} {r['policy']['samples']:,} samples (sha256 "
                                          f"{r['policy']['sha256'][:12]})" for m, r in res.items())]
    (HERE / "results.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0 if res else 2


if __name__ == "__main__":
    np.set_printoptions(precision=3)
    raise SystemExit(main())
