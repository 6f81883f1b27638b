"""Does CACDA-CRL's stage-1 skill (avoiding UAVs from communication alone) reach scene 1?

    python experiments/transfer_gap/stage1_on_bench.py [--trials 20] [--scenes scene1] [--workers 2]
        [--stage1 FILE ...] [--stage2 FILE ...] [--episodes 3] [--name stage1_on_bench]
        -> experiments/transfer_gap/NAME.json, NAME.md

CRL's stage 1 trains the partial network (no LiDAR input; §3.5) on Table 3's obstacle-free
12-UAV crossing (18 m circle), where its selected actor (`experiments/train/cacda-crl/
policy_stage1.pt`) reached 100 % mean-action arrivals; stage 2 starts from it. Scene 1 is a
6-UAV swap across a 6 m circle. This flies stage-1 actors (--stage1: CRL's shipped one, and e.g.
`experiments/train/probe-stage1-scale/policy_stage1.pt`, trained with `--stage1-scale`) and the
shipped stage-2 actor (--stage2, default what eval flies):

1. on the bench, with eval's trials (same seeds, §4.1's height noise, mean action); a stage-1
   actor flies as the full network `expand_partial` makes of it (LiDAR weights zero: it computes
   exactly what the partial network computes and ignores the ring). Eval refuses stage-1 files
   (they are not a Table 5 method): this is a diagnostic, not a fifth method;
2. in the 2-D trainer, the same scenes (cascade.py's `trainer_rates`: mean action, UAVs flying on
   after a contact as on the bench, --episodes episodes, the first from the scene's starts, the
   others moved by N(0, 0.1 m)), in the unicycle and world_lag motion models, so a bench-only
   effect shows as a difference between the columns;
3. in the 2-D trainer, Table 3's crossing itself scaled by k = 1/3 ... 1 (k = 1/3: starts 6 m
   from the centre, as scene 1's), which separates the scene's size from everything else.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import sys
from pathlib import Path

import numpy as np

from cacda_bench.eval.runner import TrialSpec, run_trial
from cacda_bench.policies.files import read_checkpoint
from cacda_bench.policies.learned import POLICY_DIR, LearnedPolicy
from cacda_bench.policies.network import ActorCritic, expand_partial

HERE = Path(__file__).resolve().parent
ROOT = POLICY_DIR.parents[1]
sys.path.insert(0, str(HERE))
from cascade import trainer_rates  # noqa: E402

STAGE1 = POLICY_DIR / "cacda-crl" / "policy_stage1.pt"
SCALES = (1 / 3, 0.5, 0.75, 1.0)


class Stage1Policy(LearnedPolicy):
    """A CRL stage-1 (partial) actor flown as the full network that computes the same actions."""

    def __init__(self, path: Path = STAGE1):
        ck = read_checkpoint(path)
        if ck.get("stage") != "stage1" or ck["network"].get("lidar"):
            raise SystemExit(f"{path}: not a stage-1 partial network ({ck.get('stage')}, {ck['network']})")
        partial = ActorCritic(lidar=False, sigma=ck["network"]["sigma"])
        partial.actor.load_state_dict(ck["actor"])
        self.name, self.comm, self.path = "cacda-crl", bool(ck.get("comm", True)), path
        self.model = expand_partial(partial).eval()
        self.samples = int(ck["selected"]["samples"])
        self.info = {"path": _shown(path), "stage": "stage1", "selected": ck["selected"],
                     "scale": ck.get("scale", [1.0, 1.0])}


def _shown(p: Path) -> str:
    p = p.resolve()
    return str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(p)


def _actor(key: str) -> LearnedPolicy:
    kind, _, path = key.partition(":")
    return Stage1Policy(Path(path)) if kind == "stage1" else LearnedPolicy("cacda-crl", Path(path))


def _trial(args: tuple[str, str, int]) -> dict:
    key, scene, seed = args
    o = run_trial(TrialSpec(scene, "cacda-crl", seed, seed), policy=_actor(key))
    m = o.metrics
    return {"anc": m["anc"], "uav_uav": m["uav_uav"], "uav_obstacle": m["uav_obstacle"],
            "success_rate": m["success_rate"], "time": m["time"], "min_separation": m["min_separation"]}


def summary(rows: list[dict]) -> dict:
    times = [r["time"] for r in rows if r["time"] is not None and r["time"] == r["time"]]
    return {"trials": len(rows), "anc": float(np.mean([r["anc"] for r in rows])),
            "anc_std": float(np.std([r["anc"] for r in rows])),
            "uav_uav": float(np.mean([r["uav_uav"] for r in rows])),
            "uav_obstacle": float(np.mean([r["uav_obstacle"] for r in rows])),
            "arrived": float(np.mean([r["success_rate"] for r in rows])),
            "time": float(np.mean(times)) if times else None,
            "min_separation": float(np.min([r["min_separation"] for r in rows]))}


def _rates(pol: LearnedPolicy, scene: str, motion: str, episodes: int, scale: float = 1.0) -> dict:
    t = trainer_rates(pol, scene, False, motion, episodes, 0.1, scale=scale)
    return {"collided": float(np.mean(t["collided"])), "arrived_clean": float(np.mean(t["arrived_clean"])),
            "closest_uav": float(np.min(t["closest_uav"]))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--scenes", nargs="+", default=["scene1"])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--episodes", type=int, default=3, help="2-D trainer episodes per case")
    ap.add_argument("--stage1", type=Path, nargs="+", default=[STAGE1], help="stage-1 policy files")
    ap.add_argument("--stage2", type=Path, nargs="+", default=None,
                    help="CRL's stage-2 policy files (default: the shipped one, as eval flies it)")
    ap.add_argument("--name", default="stage1_on_bench",
                    help="the results' file name: experiments/transfer_gap/NAME.json, NAME.md")
    args = ap.parse_args()
    stage2 = [LearnedPolicy("cacda-crl", p) for p in (args.stage2 or [None])]
    keys = [f"stage1:{p}" for p in args.stage1] + [f"stage2:{s.path}" for s in stage2]
    actors = {k: _actor(k) for k in keys}
    label = {k: f"{'stage 1' if k.startswith('stage1') else 'stage 2'} `{_shown(Path(a.info['path']))}`"
             for k, a in actors.items()}
    jobs = [(k, s, i) for s in args.scenes for k in keys for i in range(args.trials)]
    with mp.get_context("spawn").Pool(args.workers) as pool:
        rows = pool.map(_trial, jobs)
    res: dict = {"trials": args.trials, "seeds": f"0-{args.trials - 1}", "episodes": args.episodes,
                 "actors": {label[k]: actors[k].info for k in keys}, "bench": {}, "scaled_crossing": {}}
    for s in args.scenes:
        res["bench"][s] = {}
        for k in keys:
            r = summary([r for j, r in zip(jobs, rows, strict=True) if j[:2] == (k, s)])
            for motion in ("unicycle", "world_lag"):
                r[f"trainer_{motion}"] = _rates(actors[k], s, motion, args.episodes)
            res["bench"][s][label[k]] = r
    for k in keys:
        res["scaled_crossing"][label[k]] = {
            f"{sc:.2f}": _rates(actors[k], "stage1", "unicycle", args.episodes, sc) for sc in SCALES}
    (HERE / f"{args.name}.json").write_text(json.dumps(res, indent=2) + "\n")
    cmd = (f"python experiments/transfer_gap/stage1_on_bench.py --trials {args.trials} --scenes "
           f"{' '.join(args.scenes)} --episodes {args.episodes} --stage1 "
           + " ".join(_shown(p) for p in args.stage1)
           + (" --stage2 " + " ".join(_shown(p) for p in args.stage2) if args.stage2 else "")
           + (f" --name {args.name}" if args.name != "stage1_on_bench" else ""))
    lines = ["# CACDA-CRL's stage-1 actors on the bench and in the trainer, beside its stage-2 actor", "",
             f"`{cmd}`", ""]
    for k in keys:
        info = actors[k].info
        sel = info.get("selected") or {}
        extra = f", stage-1 scale U{tuple(info['scale'])}" if "scale" in info else ""
        lines.append(f"- {label[k]}: selected iteration {sel.get('iteration')} "
                     f"({int(sel.get('samples') or 0):,} samples){extra}")
    lines += ["", "Bench: mean action, eval's seeds and height noise. Trainer: "
              f"{args.episodes} mean-action episodes per case; share of UAVs ever inside eq. 9's "
              "2 r_s = 1.0 m of another (UAVs fly on), and the closest approach.", "",
              "| scene | actor | bench ANC (std) | UAV–UAV | UAV–obstacle | arrived | time of arrivals (s) "
              "| closest (m) | trainer unicycle: collided, closest | trainer world_lag: collided, closest |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for s, by in res["bench"].items():
        for lab, r in by.items():
            t = f"{r['time']:.2f}" if r["time"] is not None else "–"
            lines.append(f"| {s} | {lab} | {r['anc']:.2f} ({r['anc_std']:.2f}) | {r['uav_uav']:.2f} | "
                         f"{r['uav_obstacle']:.2f} | {100 * r['arrived']:.0f} % | {t} | "
                         f"{r['min_separation']:.2f} | " + " | ".join(
                             f"{100 * r[m]['collided']:.0f} %, {r[m]['closest_uav']:.2f} m"
                             for m in ("trainer_unicycle", "trainer_world_lag")) + " |")
    lines += ["", "Table 3's 12-UAV crossing scaled by k in the trainer (unicycle; k = 0.33: starts 6 m from "
              "the centre, as scene 1's): UAVs collided / arrived clean, closest approach.", "",
              "| actor | " + " | ".join(f"k = {sc:.2f}" for sc in SCALES) + " |",
              "|---|" + "---|" * len(SCALES)]
    for lab, by in res["scaled_crossing"].items():
        lines.append(f"| {lab} | " + " | ".join(
            f"{100 * r['collided']:.0f} % / {100 * r['arrived_clean']:.0f} %, {r['closest_uav']:.2f} m"
            for r in by.values()) + " |")
    (HERE / f"{args.name}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
