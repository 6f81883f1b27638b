"""Which UAVs miss their goals, on the bench and in the trainer flying the same scene, and where they end.

    python experiments/transfer_gap/arrivals_per_uav.py --policy FILE [--ranges none 5] [--trials 10]
        [--scenes scene2] [--workers 2] [--name NAME]
        -> experiments/transfer_gap/arrivals_per_uav[_NAME].json, arrivals_per_uav[_NAME].md

obstacle_hits_comm5-1000.md: the shipped CRL actor observing its neighbour saturated at 5 m arrives
with 51 of scene 2's 60 UAVs (10 trials) on the bench where it had 40, but the 2-D trainer flying the
same scene shows no such gain (41-43 of 60 with the range or without). This flies the actor (mean
action) with each neighbour range of --ranges ("none": eq. 5's nearest UAV at any distance)

1. on the bench as eval flies it (--trials seeded trials, §4.1's height noise, the moving cylinder);
2. in the 2-D trainer (world_lag motion, ring visibility, as the runs train; the cylinder moving as
   the trainer moves it since 2026-12-17), --trials episodes (ring noise seeds 0..N-1), UAVs flying
   on after a contact as on the bench, for the scene's time limit,

and reports for each UAV its arrival share, and for every UAV that does not arrive where it ends: its
distance to its goal at the time limit, the least distance it reached, and the path it flew in the
last 10 s against its net displacement then (an orbit or a stall near the goal shows as a small
final distance; a UAV held behind an obstacle as a large one with a short path).
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import sys
from pathlib import Path

import numpy as np
import torch

from cacda_bench.eval.runner import TrialSpec, run_trial
from cacda_bench.model.scene import load_scene
from cacda_bench.policies.files import read_checkpoint
from cacda_bench.policies.learned import LearnedPolicy
from cacda_bench.train.sim2d import ARRIVED, Sim2D, Sim2DConfig
from cacda_bench.train.trainer import mean_actions

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
DT = 0.1  # s, the policy period and the bench's track rate
TAIL = 100  # steps of DT: the last 10 s
ORBIT_PATH = 2.0  # m flown in the last 10 s (a hovering or stalled UAV flies less)
ORBIT_NEAR = 3.0  # m from the goal at the end


def _shown(p: Path) -> str:
    p = p.resolve()
    return str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(p)


def _ends(track: np.ndarray, goal: np.ndarray) -> dict:
    """Where a UAV that did not arrive ended: (T, 2) track at DT, its goal."""
    d = np.hypot(*(track - goal).T)
    tail = track[-TAIL:]
    path = float(np.sum(np.hypot(*np.diff(tail, axis=0).T)))
    net = float(np.hypot(*(tail[-1] - tail[0])))
    return {"final": round(float(d[-1]), 2), "least": round(float(d.min()), 2),
            "tail_path": round(path, 2), "tail_net": round(net, 2),
            "orbit": is_orbit(path, net, float(d[-1])),
            "end": [round(float(v), 2) for v in track[-1]]}


def is_orbit(path: float, net: float, final: float) -> bool:
    """Circling near the goal: over the last 10 s it flew at least ORBIT_PATH m but got at most a
    quarter of that anywhere, and it ends within ORBIT_NEAR m of its goal."""
    return path >= ORBIT_PATH and net <= 0.25 * path and final <= ORBIT_NEAR


def _policy(path: str, r: float | None) -> LearnedPolicy:
    torch.set_num_threads(1)
    pol = LearnedPolicy(str(read_checkpoint(Path(path))["method"]), Path(path))
    pol.comm_range = r
    return pol


def bench_run(args: tuple[str, str, float | None, int]) -> dict:
    path, scene_name, r, seed = args
    pol = _policy(path, r)
    scene = load_scene(scene_name)
    o = run_trial(TrialSpec(scene, pol.name, seed, seed), policy=pol)  # type: ignore[arg-type]
    arr = np.isfinite(np.array(o.metrics["arrival_times"], dtype=float))
    goals = np.array([u.goal for u in scene.uavs], dtype=float)
    return {"arrived": arr.tolist(),
            "ends": {str(i): _ends(o.tracks[:, i], goals[i]) for i in range(scene.n_uavs) if not arr[i]}}


def trainer_run(args: tuple[str, str, float | None, int]) -> dict:
    path, scene_name, r, seed = args
    pol = _policy(path, r)
    scene = load_scene(scene_name)
    sim = Sim2D(Sim2DConfig(n_envs=1, lidar=True, comm=pol.comm, comm_range=r, motion="world_lag",
                            visibility="ring", max_steps=round(scene.time_limit / DT),
                            collision_terminal=False, seed=seed), scene=scene)
    track = [sim.pos[0].copy()]
    while not sim.finished().all():
        sim.step(mean_actions(pol.model, sim))
        track.append(sim.pos[0].copy())
    arr = sim.status[0] == ARRIVED
    tr = np.array(track)
    return {"arrived": arr.tolist(),
            "ends": {str(i): _ends(tr[:, i], sim.env_goals[0, i]) for i in range(scene.n_uavs) if not arr[i]}}


def parse_range(s: str) -> float | None:
    """A --range/--ranges value: 'none' (eq. 5's neighbour at any distance) or metres > 0."""
    if s == "none":
        return None
    try:
        v = float(s)
    except ValueError:
        raise argparse.ArgumentTypeError(f"neighbour range {s!r}: give 'none' or metres") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"neighbour range {s!r}: must be > 0 m and finite")
    return v


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--policy", type=Path, required=True, help="a learned policy file")
    ap.add_argument("--ranges", type=parse_range, nargs="+", default=[None, 5.0])
    ap.add_argument("--trials", type=int, default=10)
    ap.add_argument("--scenes", nargs="+", default=["scene2"])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--name", default="")
    args = ap.parse_args(argv)
    if not args.policy.is_file():
        ap.error(f"--policy {args.policy}: no such file")
    path = str(args.policy)
    res: dict = {"policy": _shown(args.policy), "trials": args.trials, "cases": []}
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(args.workers) as pool:
        for s in args.scenes:
            for r in args.ranges:
                for where, fn in (("bench", bench_run), ("trainer", trainer_run)):
                    runs = pool.map(fn, [(path, s, r, k) for k in range(args.trials)])
                    res["cases"].append({"scene": s, "range": r, "where": where, "runs": runs})
                    n = sum(sum(x["arrived"]) for x in runs)
                    print(s, r, where, f"{n}/{sum(len(x['arrived']) for x in runs)}", flush=True)
    stem = "arrivals_per_uav" + (f"_{args.name}" if args.name else "")
    (HERE / f"{stem}.json").write_text(json.dumps(res, indent=1) + "\n")
    (HERE / f"{stem}.md").write_text(report(res, args))
    print(report(res, args))
    return 0


def report(res: dict, args: argparse.Namespace) -> str:
    rs = " ".join("none" if r is None else f"{r:g}" for r in args.ranges)
    cmd = (f"python experiments/transfer_gap/arrivals_per_uav.py --policy {res['policy']} --ranges {rs} "
           f"--trials {args.trials} --scenes {' '.join(args.scenes)}"
           + (f" --name {args.name}" if args.name else ""))
    lines = ["# Which UAVs miss their goals, bench and trainer", "", f"`{cmd}`", "",
             "Mean action. Bench: eval's seeded trials. Trainer: world_lag / ring, the cylinder moving, UAVs "
             "flying on after a contact, the scene's time limit. Range: the neighbour observed at most "
             "that far (\"none\": eq. 5 as the paper). Per UAV: share of runs arrived.", ""]
    lines += ["| scene | range | where | per UAV (1, 2, ...) | all | missed: orbits |",
              "|---|---|---|---|---|---|"]
    for c in res["cases"]:
        a = np.array([x["arrived"] for x in c["runs"]], dtype=float)
        orbits = sum(e["orbit"] for x in c["runs"] for e in x["ends"].values())
        lines.append(f"| {c['scene']} | {c['range'] or 'none'} | {c['where']} | "
                     + " ".join(f"{v:.0%}" for v in a.mean(axis=0)) + f" | {int(a.sum())}/{a.size} | "
                     f"{orbits}/{a.size - int(a.sum())} |")
    lines += ["", "Every UAV that did not arrive: distance to its goal at the time limit and the least it "
              "reached (m), its path over the last 10 s against its net displacement then (m), where it "
              "ended. An orbit: at least 2 m flown in the last 10 s for a net displacement of at most a "
              "quarter of that, ending within 3 m of the goal.", "",
              "| scene | range | where | UAV | runs missed | of which orbits | final (median) | "
              "least (median) | last 10 s path / net (median) | ends (first three) |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for c in res["cases"]:
        misses: dict[int, list[dict]] = {}
        for x in c["runs"]:
            for i, e in x["ends"].items():
                misses.setdefault(int(i), []).append(e)
        for i in sorted(misses):
            m = misses[i]

            def med(k: str, m: list[dict] = m) -> float:
                return float(np.median([e[k] for e in m]))

            ends = "; ".join(f"({e['end'][0]:.1f}, {e['end'][1]:.1f})" for e in m[:3])
            lines.append(f"| {c['scene']} | {c['range'] or 'none'} | {c['where']} | {i + 1} | {len(m)} | "
                         f"{sum(e['orbit'] for e in m)} | {med('final'):.2f} | {med('least'):.2f} | "
                         f"{med('tail_path'):.1f} / "
                         f"{med('tail_net'):.1f} | {ends} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
