"""Where scenes 2-3's obstacle hits happen, and what the training fields show there: near the goals.

    python experiments/transfer_gap/goal_obstacles.py --policy FILE [FILE ...] [--trials 6]
        [--name NAME]
        -> experiments/transfer_gap/goal_obstacles[_NAME].json, goal_obstacles[_NAME].md

obstacle_hits.md: what is left of the shipped CRL's scene 2-3 obstacle contacts happens in the trainer
too, at two obstacles per scene (scene 2's diamond at (7.5, 2.5) between two goals; scene 3's trapezoid
and triangle 3.5-4.7 m before three goals). Random fields (train/obstacles.py) are drawn about stage 2's
places, all within ~9 m of its centre, and its goals are 15 m out. So this measures

1. how far each goal is from its nearest obstacle: in stage 2's training layout as the runs since
   2026-12-17 draw it (turned, shifted within 5 m, random field; 200 resets) and with
   `--goal-obstacles 3` (2026-12-17), and in scenes 2-3;
2. per actor (mean action), in the trainer flying scenes 2-3 without their cylinder (world_lag, ring;
   obstacle_hits.py's case 3, --trials episodes), each UAV–obstacle event's distance from that UAV to
   its own goal;
3. per actor, the stage-2 training layout (turned, shifted, random field; 3 seeds x 8 environments,
   mean action, collisions terminal as in training) without and with 3 goal obstacles: arrived /
   collided.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

import numpy as np
import torch

from cacda_bench.model.scene import load_scene
from cacda_bench.policies.files import read_checkpoint
from cacda_bench.policies.learned import LearnedPolicy
from cacda_bench.task.layout import Layout
from cacda_bench.train.sim2d import Sim2D, Sim2DConfig
from cacda_bench.train.trainer import evaluate_policy

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from obstacle_hits import _shown, obstacle_labels, trainer_run  # noqa: E402  (case 3's rollout)

QUANTILES = (0.01, 0.05, 0.1, 0.25, 0.5)
RESETS = 200  # of stage 2's training layout, per goal-obstacle count
GOAL_OBSTACLES = (0, 3)


def training_goal_clearances(goal_obstacles: int) -> np.ndarray:
    """Every goal's distance (m) to its nearest obstacle over RESETS resets of the 2026-12-17 layout."""
    sim = Sim2D(Sim2DConfig(n_envs=10, lidar=False, rotate=True, shift=5.0, random_obstacles=True,
                            goal_obstacles=goal_obstacles, seed=3))
    out = []
    for k in range(RESETS):
        e = k % sim.config.n_envs
        sim.reset_env(e)
        out.append(sim.obstacles.distances(e, sim.env_goals[e]))
    return np.concatenate(out)


def scene_goal_clearances(name: str) -> np.ndarray:
    scene = dataclasses.replace(load_scene(name), dynamic_obstacles=())
    sim = Sim2D(Sim2DConfig(n_envs=1, lidar=False), scene=scene)
    return sim.obstacles.distances(0, sim.env_goals[0])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--policy", type=Path, nargs="+", required=True, help="learned policy files")
    ap.add_argument("--trials", type=int, default=6, help="trainer episodes per scene (part 2)")
    ap.add_argument("--name", default="", help="suffix of the output files (goal_obstacles_NAME.*)")
    args = ap.parse_args(argv)
    if args.trials < 1:
        print(f"error: --trials {args.trials}: expected at least 1", file=sys.stderr)
        return 2
    for p in args.policy:
        if not p.is_file():
            print(f"error: --policy {p}: no such file", file=sys.stderr)
            return 2
    torch.set_num_threads(1)
    res: dict = {"trials": args.trials, "training": {}, "scenes": {}, "actors": {}}
    clear = {k: training_goal_clearances(k) for k in GOAL_OBSTACLES}
    for k, d in clear.items():
        qs = np.quantile(d, QUANTILES).tolist()
        res["training"][str(k)] = {"quantiles": dict(zip(map(str, QUANTILES), qs, strict=True)),
                                   "goals": int(d.size)}
    train0 = clear[0]
    for s in ("scene2", "scene3"):
        c = scene_goal_clearances(s)
        res["scenes"][s] = {"goal_clearance": c.tolist(),
                            "training_share_closer": float(np.mean(train0 < c.min()))}
    for p in args.policy:
        pol = LearnedPolicy(str(read_checkpoint(p)["method"]), p)
        r: dict = {"hits": {}, "field": {}}
        for s in ("scene2", "scene3"):
            scene = dataclasses.replace(load_scene(s), dynamic_obstacles=())
            labels = obstacle_labels(scene)
            hits = []
            for seed in range(args.trials):
                events, _ = trainer_run(pol, scene, seed)
                hits += [{"obstacle": labels[e["other"]], "goal_distance": e["goal_distance"]}
                         for e in events if e["kind"] == "uav_obstacle"]
            r["hits"][s] = hits
        for k in GOAL_OBSTACLES:
            lay = Layout(rotate=True, shift=5.0, random_obstacles=True, goal_obstacles=k)
            ev = [evaluate_policy(pol.model, "stage2", lidar=True, comm=pol.comm, comm_range=pol.comm_range,
                                  n_envs=8, seed=seed, motion="world_lag", visibility="ring", layout=lay)
                  for seed in range(3)]
            r["field"][str(k)] = {m: float(np.mean([e[m] for e in ev]))
                                  for m in ("success_rate", "collision_rate")}
        res["actors"][_shown(p)] = r
        print(_shown(p), json.dumps(r["field"]), flush=True)
    stem = "goal_obstacles" + (f"_{args.name}" if args.name else "")
    (HERE / f"{stem}.json").write_text(json.dumps(res, indent=2) + "\n")
    cmd = ("python experiments/transfer_gap/goal_obstacles.py --policy "
           + " ".join(_shown(p) for p in args.policy) + f" --trials {args.trials}"
           + (f" --name {args.name}" if args.name else ""))
    q = " / ".join(f"{100 * x:g} %" for x in QUANTILES)
    lines = ["# Obstacles near the goals: scenes 2-3, the training layout, and where the actors hit", "",
             f"`{cmd}`", "",
             "Each goal's distance to its nearest obstacle's footprint, m. Training: stage 2 turned, "
             f"shifted within 5 m, random field (the runs since 2026-12-17), {RESETS} resets; quantiles "
             f"{q}.", "",
             "| layout | goals | quantiles (m) |", "|---|---|---|"]
    for k, t in res["training"].items():
        lines.append(f"| stage 2, {k} goal obstacles | {t['goals']} | "
                     + " / ".join(f"{v:.2f}" for v in t["quantiles"].values()) + " |")
    for s, c in res["scenes"].items():
        lines.append(f"| {s} | {len(c['goal_clearance'])} | "
                     + ", ".join(f"{v:.2f}" for v in c["goal_clearance"])
                     + " (training goals closer than its nearest: "
                     f"{100 * c['training_share_closer']:.1f} %) |")
    lines += ["", f"Trainer flying scenes 2-3 without their cylinder (world_lag, ring, mean action, "
                  f"{args.trials} episodes, UAVs fly on after a contact): each UAV–obstacle eq. 9 event "
                  "(R_s = 0.5 m) with that UAV's distance to its own goal.", "",
              "| actor | scene | events per episode | within 5 m of own goal | distances (m) |",
              "|---|---|---|---|---|"]
    for name, r in res["actors"].items():
        for s, hits in r["hits"].items():
            d = sorted(h["goal_distance"] for h in hits)
            near = sum(x <= 5.0 for x in d)
            lines.append(f"| `{name}` | {s} | {len(d) / args.trials:.2f} | {near} of {len(d)} | "
                         + (", ".join(f"{x:.1f}" for x in d) or "–") + " |")
    lines += ["", "The stage-2 training layout (turned, shifted, random field), 3 seeds x 8 environments, "
                  "mean action, collisions terminal: share of UAVs arrived / collided.", "",
              "| actor | " + " | ".join(f"{k} goal obstacles" for k in GOAL_OBSTACLES) + " |",
              "|---|" + "---|" * len(GOAL_OBSTACLES)]
    for name, r in res["actors"].items():
        lines.append(f"| `{name}` | " + " | ".join(
            f"{100 * f['success_rate']:.0f} % / {100 * f['collision_rate']:.0f} %"
            for f in r["field"].values()) + " |")
    (HERE / f"{stem}.md").write_text("\n".join(lines) + "\n")
    print("wrote", HERE / f"{stem}.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
