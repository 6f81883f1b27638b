"""A probe on the bench: do the learned actors' goal orbits go if each goal looks at least F m away?

    python experiments/transfer_gap/goal_floor.py [--methods cacda-crl ppo-nc] [--floor 3] [--trials 20]
        [--scenes scene1 scene2 scene3] [--workers 2] [--name NAME]
        -> experiments/transfer_gap/goal_floor[_NAME].json, goal_floor[_NAME].md

goal_capture_floor3.md: in the trainer, the shipped CRL actor reaches 533 of 640 nearby goals instead of
426 when it sees each goal at least 3 m away in its own direction (the goal enters its network in units of
10 m, so near the goal its offset is a weak input), while PPO-NC's circles stay. This flies Table 5's
trials (eval's seeds 0..N-1, the shipped policies) on the bench twice, as eval flies them and with the
adapter's goal observation floored at F m (its direction kept; arrival still needs d_g = 0.5 m of the true
goal), on this machine both, and reports eval's per-scene summary and each UAV's arrival share. A probe
of the cause, not a method: no actor was trained with the floor.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from multiprocessing import get_context
from pathlib import Path

from cacda_bench.eval.runner import TrialSpec, run_trial
from cacda_bench.policies.learned import LearnedPolicy, default_checkpoint, shown_path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from neighbour_range import summary  # eval's summary with each UAV's arrival share

HERE = Path(__file__).resolve().parent


class FlooredGoal(LearnedPolicy):
    """The shipped adapter, each goal observed at least `floor` m away in its own direction (or at
    least the actor's own trained floor, if that is farther)."""

    def __init__(self, method: str, path: Path, floor: float):
        super().__init__(method, path)
        self.goal_floor = max(self.goal_floor, floor)


def _fly(job: tuple[str, str, int, float]) -> dict:
    import torch

    torch.set_num_threads(1)
    method, scene, seed, floor = job
    path = default_checkpoint(method)
    policy = FlooredGoal(method, path, floor) if floor > 0.0 else LearnedPolicy(method, path)
    return run_trial(TrialSpec(scene, method, seed, seed), policy=policy).metrics


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--methods", nargs="+", default=["cacda-crl", "ppo-nc"],
                    choices=("cacda-crl", "cacda-drl", "ppo-nc"))
    ap.add_argument("--floor", type=float, default=3.0, metavar="F")
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--scenes", nargs="+", default=["scene1", "scene2", "scene3"])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--name", default="")
    args = ap.parse_args(argv)
    if not (math.isfinite(args.floor) and args.floor > 0.0) or args.trials < 1:
        print(f"error: --floor {args.floor} / --trials {args.trials}: expected F > 0 m and 1 or more trials",
              file=sys.stderr)
        return 2
    jobs = [(m, s, k, f) for m in args.methods for s in args.scenes for f in (0.0, args.floor)
            for k in range(args.trials)]
    with get_context("spawn").Pool(args.workers) as pool:  # a fork after torch has run can hang
        flown = pool.map(_fly, jobs, chunksize=1)
    res: dict = {"floor": args.floor, "trials": args.trials, "methods": {}}
    for m in args.methods:
        res["methods"][m] = {"policy": shown_path(default_checkpoint(m)), "scenes": {
            s: {key: summary([x for j, x in zip(jobs, flown, strict=True) if j[:2] == (m, s) and j[3] == f])
                for key, f in (("as_flown", 0.0), ("floored", args.floor))} for s in args.scenes}}
    stem = "goal_floor" + (f"_{args.name}" if args.name else "")
    (HERE / f"{stem}.json").write_text(json.dumps(res, indent=1) + "\n")
    cmd = " ".join(["python experiments/transfer_gap/goal_floor.py",
                    *(argv if argv is not None else sys.argv[1:])])
    lines = [f"# Goal observed at least {args.floor:g} m away: the bench", "", f"`{cmd}`", "",
             f"{args.trials} trials per scene (eval's seeds), both ways on this machine. ANC: eq. 9 events "
             "per trial; arrived: share of UAVs; time: mean arrival time of those that arrive; per UAV: each "
             "UAV's arrival share (UAV 1 first).", "",
             "| method | scene | goal | ANC | UAV–UAV | UAV–obstacle | arrived | time (s) | "
             "arrived per UAV |",
             "|---|---|---|---|---|---|---|---|---|"]
    for m, r in res["methods"].items():
        for s, d in r["scenes"].items():
            for key, label in (("as_flown", "as observed"), ("floored", f"floored at {args.floor:g} m")):
                x = d[key]
                t = "–" if x["time"] is None else f"{x['time']:.1f}"
                per = " ".join(f"{v:.2f}" for v in x["arrived_per_uav"])
                lines.append(f"| {m} | {s} | {label} | {x['anc']:.2f} | {x['uav_uav']:.2f} | "
                             f"{x['uav_obstacle']:.2f} | {100 * x['arrived']:.0f} % | {t} | {per} |")
    (HERE / f"{stem}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
