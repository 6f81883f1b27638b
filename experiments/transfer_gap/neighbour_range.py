"""Does a learned actor steer on a far neighbour? And what does it fly if its neighbour is seen within R m?

    python experiments/transfer_gap/neighbour_range.py [--method cacda-crl] [--policy FILE] [--range 5]
        [--trials 20] [--scenes scene1 scene2 scene3] [--workers 2] [--name NAME]
        -> experiments/transfer_gap/neighbour_range[_NAME].json, .md

Eq. 5's neighbour input is the nearest other UAV's offset at any distance (the paper sets no range).
1. Probe: the actor's mean action for synthetic observations: goal 3 m straight ahead, no obstacle in
   view (every beam at 5 m), flying 1 m/s straight, the neighbour at distances 2-28 m and eight bearings;
   an actor that ignores far neighbours commands wz near 0 for all far ones.
2. Bench: Table 5's trials (eval's seeds 0..N-1) flown with the actor's neighbour saturated at R m
   (`task.observation.saturate_neighbor`, as `train --comm-range R` trains and the adapter applies it),
   beside the same actor's committed Table 5 rows (`experiments/table5/SCENE/results.json`, used only
   where its file's sha256 is this actor's; else the script flies them too), with each UAV's arrival share.
   `--trials 0`: the probe only.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
from multiprocessing import get_context
from pathlib import Path

import numpy as np

from cacda_bench.eval.report import summarize
from cacda_bench.eval.runner import TrialSpec, run_trial
from cacda_bench.policies.learned import LearnedPolicy, default_checkpoint, shown_path
from cacda_bench.task.observation import LIDAR_BEAMS, LIDAR_FRAMES, LIDAR_RANGE

HERE = Path(__file__).resolve().parent
TABLE5 = HERE.parent / "table5"
GOAL = (3.0, 0.0)  # m, body frame: straight ahead
VELOCITY = (1.0, 0.0)  # forward speed m/s, yaw rate rad/s
DISTANCES = (2.0, 3.0, 5.0, 9.0, 28.0)  # m
BEARINGS = (0, 45, 90, 135, 180, -135, -90, -45)  # deg, CCW from straight ahead (90: left)


def _obs(nb: tuple[float, float]) -> dict[str, np.ndarray]:
    return {"lidar": np.full((LIDAR_FRAMES, LIDAR_BEAMS), LIDAR_RANGE, np.float32),
            "goal": np.array(GOAL, np.float32), "neighbor": np.array(nb, np.float32),
            "velocity": np.array(VELOCITY, np.float32)}


def probe(policy: LearnedPolicy) -> dict[str, dict[str, list[float]]]:
    """{distance: {bearing: [vx, wz]}} of the actor's mean action (its file's own neighbour range)."""
    out: dict[str, dict[str, list[float]]] = {}
    for d in DISTANCES:
        row = {}
        for b in BEARINGS:
            a = math.radians(b)
            act = policy.act([_obs((d * math.cos(a), d * math.sin(a)))])[0]
            row[str(b)] = [round(float(v), 3) for v in act]
        out[f"{d:g}"] = row
    return out


def _fly(args: tuple[str, str, int, str, float | None]) -> dict:
    method, scene, seed, path, r = args
    policy = LearnedPolicy(method, Path(path))
    policy.comm_range = r
    return run_trial(TrialSpec(scene, method, seed, seed), policy=policy).metrics


def summary(trials: list[dict]) -> dict:
    """eval's per-scene summary of the trials (ANC, time, arrivals) with the contacts' split and each
    UAV's arrival share."""
    m = summarize("", len(trials), 0, {"m": trials}, False)["methods"]["m"]
    arr = np.isfinite(np.array([t["arrival_times"] for t in trials], dtype=float))
    return {"trials": len(trials), "anc": m["anc"]["mean"],
            "uav_uav": float(np.mean([t["uav_uav"] for t in trials])),
            "uav_obstacle": float(np.mean([t["uav_obstacle"] for t in trials])),
            "arrived": m["success_rate"],
            "time": m["time"]["mean"] if math.isfinite(m["time"]["mean"]) else None,
            "arrived_per_uav": [round(float(x), 2) for x in np.mean(arr, axis=0)]}


def committed(method: str, scene: str, sha: str, trials: int) -> list[dict] | None:
    """The actor's Table 5 trials of `scene`, where that table flew this very file with seeds 0.."""
    f = TABLE5 / scene / "results.json"
    if not f.is_file():
        return None
    d = json.loads(f.read_text())
    if d.get("policies", {}).get(method, {}).get("sha256") != sha or int(d.get("seed", -1)) != 0:
        return None
    rows = d["methods"][method]["trials"]
    return rows[:trials] if len(rows) >= trials else None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--method", choices=("cacda-crl", "cacda-drl"), default="cacda-crl",
                    help="the learned method with communication whose actor is probed and flown")
    ap.add_argument("--policy", type=Path, default=None, help="its policy file (default: the shipped one)")
    ap.add_argument("--range", type=float, default=5.0, dest="r", metavar="R")
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--scenes", nargs="+", default=["scene1", "scene2", "scene3"])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--name", default="")
    args = ap.parse_args(argv)
    path = args.policy or default_checkpoint(args.method)
    if not (args.r > 0 and math.isfinite(args.r)) or args.trials < 0:
        print(f"error: --range {args.r} / --trials {args.trials}: expected R > 0 m and 0 or more trials",
              file=sys.stderr)
        return 2
    policy = LearnedPolicy(args.method, path)
    sha = hashlib.sha256(path.read_bytes()).hexdigest()
    res: dict = {"method": args.method, "policy": shown_path(path), "sha256": sha,
                 "file_comm_range": policy.comm_range,
                 "range": args.r, "trials": args.trials, "goal": GOAL, "velocity": VELOCITY,
                 "scenes": {}}
    jobs, base = [], {}
    scenes = args.scenes if args.trials else []
    for sc in scenes:
        base[sc] = committed(args.method, sc, sha, args.trials)
        for r in ([args.r] if base[sc] is not None else [args.r, None]):
            jobs += [(args.method, sc, s, str(path), r) for s in range(args.trials)]
    flown = []
    if jobs:
        with get_context("spawn").Pool(args.workers) as pool:  # a fork after torch has run can hang
            flown = pool.map(_fly, jobs, chunksize=1)
    res["probe"] = probe(policy)
    for sc in scenes:
        got = {r: [f for j, f in zip(jobs, flown, strict=True) if j[1] == sc and j[4] == r]
               for r in (args.r, None)}
        unclipped = base[sc] if base[sc] is not None else got[None]
        res["scenes"][sc] = {"as_flown": summary(unclipped), "saturated": summary(got[args.r]),
                             "as_flown_from": "table5 results.json" if base[sc] is not None else "flown here"}
    stem = "neighbour_range" + (f"_{args.name}" if args.name else "")
    (HERE / f"{stem}.json").write_text(json.dumps(res, indent=1) + "\n")
    (HERE / f"{stem}.md").write_text(report(res, argv if argv is not None else sys.argv[1:]))
    return 0


def report(res: dict, argv: list[str]) -> str:
    cmd = " ".join(["python experiments/transfer_gap/neighbour_range.py", *argv])
    r = res["range"]
    lines = [f"# The {res.get('method', 'cacda-crl')} actor and its far neighbour\n\n`{cmd}`\n",
             f"Actor: `{res['policy']}` (sha256 {res['sha256'][:12]}; its file's own neighbour range: "
             f"{res['file_comm_range'] or 'none'}).\n",
             "## 1. Probe: yaw rate commanded for a neighbour at each distance and bearing\n",
             f"Synthetic observation: goal {res['goal'][0]:g} m straight ahead, every beam at 5 m "
             f"(nothing in view), flying {res['velocity'][0]:g} m/s straight. Cells: wz rad/s (+: left), "
             "the mean action's; "
             "bearing 90 = the neighbour on the left, 180 = behind. An actor that ignored far neighbours "
             "would command about the same wz in every cell of a far row. Rows within the LiDAR's 5 m are "
             "not physical (the ring would show such a neighbour, here it shows nothing); beyond it they "
             "are what a UAV with nothing in view meets.\n",
             "| distance (m) | " + " | ".join(f"{b}°" for b in BEARINGS) + " | mean abs wz |",
             "|---|" + "---|" * (len(BEARINGS) + 1)]
    for d, row in res["probe"].items():
        wz = [row[str(b)][1] for b in BEARINGS]
        lines.append(f"| {d} | " + " | ".join(f"{w:+.2f}" for w in wz) + f" | {np.mean(np.abs(wz)):.2f} |")
    lines += ["", "The forward speed vx (m/s) commanded in the same cells:\n",
              "| distance (m) | " + " | ".join(f"{b}°" for b in BEARINGS) + " |",
              "|---|" + "---|" * len(BEARINGS)]
    for d, row in res["probe"].items():
        lines.append(f"| {d} | " + " | ".join(f"{row[str(b)][0]:.2f}" for b in BEARINGS) + " |")
    if not res["scenes"]:
        return "\n".join(lines) + "\n"
    lines += ["", f"## 2. Bench: Table 5's trials with the neighbour saturated at {r:g} m\n",
              f"{res['trials']} trials per scene, eval's seeds 0..{res['trials'] - 1}. ANC: eq. 9 events per "
              "trial; "
              "arrived: share of UAVs; time: mean arrival time of those that arrive; per UAV: each UAV's "
              "arrival share (UAV 1 first). \"as flown\": the neighbour at any distance.\n",
              "| scene | neighbour | ANC | UAV–UAV | UAV–obstacle | arrived | time (s) | arrived per UAV |",
              "|---|---|---|---|---|---|---|---|"]
    for sc, d in res["scenes"].items():
        for key, label in (("as_flown", f"any distance ({d['as_flown_from']})"),
                           ("saturated", f"within {r:g} m")):
            s = d[key]
            t = "–" if s["time"] is None else f"{s['time']:.1f}"
            per = " ".join(f"{x:.2f}" for x in s["arrived_per_uav"])
            lines.append(f"| {sc} | {label} | {s['anc']:.2f} | {s['uav_uav']:.2f} | "
                         f"{s['uav_obstacle']:.2f} | {100 * s['arrived']:.0f} % | {t} | {per} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    raise SystemExit(main())
