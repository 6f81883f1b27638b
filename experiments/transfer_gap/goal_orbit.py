"""Why do some UAVs of a collision-free actor never arrive? Each non-arrival, measured.

    python experiments/transfer_gap/goal_orbit.py [--stage1 FILE ...] [--policy FILE ...]
        [--trials 5] [--scales 0.33 0.5 0.75 1.0]
        -> experiments/transfer_gap/goal_orbit.json, goal_orbit.md

stage1_on_bench.md found CRL's scaled stage-1 actor (`experiments/train/probe-stage1-scale/
policy_stage1.pt`) collision-free in scene 1 but with 22 % of its UAVs short of their goals after
60 s. This flies actors (--stage1: stage-1 files, flown as stage1_on_bench.py flies them; --policy:
stage-2 files) with the mean action

1. in the 2-D trainer (world_lag motion, ring visibility, as the runs train) on Table 3's crossing
   scaled by each k of --scales, one episode of 100 s each (UAVs fly on after a contact);
2. on the bench, scene 1, --trials of eval's seeded trials (60 s),

and, for every UAV that has not arrived when its episode ends, reports over its last 10 s: its mean
distance to the goal, the path it flew, the net displacement, the mean commanded [vx, wz] (trainer)
and the radius of the circle those commands turn, vx / wz. An orbit shows as a long path with a
small displacement, about a circle of radius vx / wz at a steady distance from the goal.
d_g = 0.5 m (Table 1): the UAV arrives only inside it. Eq. 10's angular penalty starts at w_m.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from cacda_bench.eval.runner import TrialSpec, run_trial
from cacda_bench.model.scene import load_scene
from cacda_bench.policies.learned import LearnedPolicy
from cacda_bench.task.reward import RewardConfig
from cacda_bench.train.sim2d import ARRIVED, Sim2D, Sim2DConfig
from cacda_bench.train.trainer import mean_actions

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from stage1_on_bench import Stage1Policy, _shown  # noqa: E402

WINDOW_S = 10.0
DT = 0.1  # s, the policy period (tracks and the trainer step)


def _tail(track: np.ndarray, goal: np.ndarray) -> dict:
    """A UAV's last WINDOW_S of (T, 2) positions: distance to goal, path, displacement."""
    w = track[-int(WINDOW_S / DT):]
    return {"goal_distance": float(np.mean(np.linalg.norm(w - goal, axis=1))),
            "final_goal_distance": float(np.linalg.norm(w[-1] - goal)),
            "path": float(np.sum(np.linalg.norm(np.diff(w, axis=0), axis=1))),
            "displacement": float(np.linalg.norm(w[-1] - w[0]))}


def trainer_case(policy: LearnedPolicy, scale: float) -> dict:
    sim = Sim2D(Sim2DConfig(scene="stage1", n_envs=1, lidar=True, comm=policy.comm,
                            comm_range=policy.comm_range,
                            motion="world_lag", visibility="ring", scale=(scale, scale), max_steps=1000,
                            collision_terminal=False))  # UAVs fly on after a contact, as on the bench
    pos, acts = [], []
    while not sim.finished().all():
        a = mean_actions(policy.model, sim)
        pos.append(sim.pos[0].copy())
        acts.append(a[0].copy())
        sim.step(a)
    track, act = np.array(pos), np.array(acts)
    n_win = int(WINDOW_S / DT)
    misses = []
    for i in np.where(sim.status[0] != ARRIVED)[0]:
        vx, wz = act[-n_win:, i].mean(axis=0)
        misses.append({"uav": int(i), **_tail(track[:, i], sim.env_goals[0, i]),
                       "command": [float(vx), float(wz)],
                       "turn_radius": float(vx / abs(wz)) if abs(wz) > 1e-6 else None})
    return {"uavs": sim.N, "arrived": int(np.sum(sim.status[0] == ARRIVED)), "misses": misses}


def bench_case(policy: LearnedPolicy, seed: int) -> dict:
    o = run_trial(TrialSpec("scene1", "cacda-crl", seed, seed), policy=policy)
    goals = np.array([u.goal for u in load_scene("scene1").uavs])
    arrived = np.isfinite(np.array(o.metrics["arrival_times"], dtype=float))
    misses = [{"uav": int(i), **_tail(o.tracks[:, i], goals[i])} for i in np.where(~arrived)[0]]
    return {"uavs": len(goals), "arrived": len(goals) - len(misses), "anc": o.metrics["anc"],
            "misses": misses}


def _row(misses: list[dict]) -> str:
    if not misses:
        return "– | – | – | – | –"
    g = [m["goal_distance"] for m in misses]
    p = [m["path"] for m in misses]
    d = [m["displacement"] for m in misses]
    cmd = [m["command"] for m in misses if "command" in m]
    r = [m["turn_radius"] for m in misses if m.get("turn_radius") is not None]
    c = (f"[{np.mean([x[0] for x in cmd]):.2f}, {np.mean([x[1] for x in cmd]):.2f}]" if cmd else "–")
    return (f"{min(g):.2f}-{max(g):.2f} | {np.mean(p):.1f} | {np.mean(d):.2f} | {c} | "
            + (f"{min(r):.2f}-{max(r):.2f}" if r else "–"))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--stage1", type=Path, nargs="*", default=[], help="stage-1 policy files")
    ap.add_argument("--policy", type=Path, nargs="*", default=[], help="stage-2 policy files (CRL)")
    ap.add_argument("--trials", type=int, default=5, help="bench scene-1 trials (eval's seeds 0..N-1)")
    ap.add_argument("--scales", type=float, nargs="+", default=[0.33, 0.5, 0.75, 1.0])
    args = ap.parse_args()
    if not args.stage1 and not args.policy:
        ap.error("give --stage1 and/or --policy files")
    actors: dict[str, LearnedPolicy] = {}
    for p in args.stage1:
        actors[f"stage 1 `{_shown(p)}`"] = Stage1Policy(p)
    for p in args.policy:
        actors[f"stage 2 `{_shown(p)}`"] = LearnedPolicy("cacda-crl", p)
    rew = RewardConfig()
    res: dict = {"window_s": WINDOW_S, "d_g": rew.d_g, "w_m": rew.w_m, "trials": args.trials, "actors": {}}
    for name, pol in actors.items():
        res["actors"][name] = {
            "trainer": {f"{k:.2f}": trainer_case(pol, k) for k in args.scales},
            "bench_scene1": [bench_case(pol, s) for s in range(args.trials)]}
    (HERE / "goal_orbit.json").write_text(json.dumps(res, indent=2) + "\n")
    cmd = ("python experiments/transfer_gap/goal_orbit.py"
           + (" --stage1 " + " ".join(_shown(p) for p in args.stage1) if args.stage1 else "")
           + (" --policy " + " ".join(_shown(p) for p in args.policy) if args.policy else "")
           + f" --trials {args.trials} --scales " + " ".join(f"{k:g}" for k in args.scales))
    lines = ["# UAVs that never arrive: where they are and what they fly", "", f"`{cmd}`", "",
             f"Over each missing UAV's last {WINDOW_S:.0f} s (mean action). d_g = {rew.d_g} m; eq. 10 "
             f"penalizes |wz| above w_m = {rew.w_m} rad/s. Trainer: world_lag / ring, Table 3's crossing "
             "scaled by k, one 100 s episode; bench: scene 1, eval's seeds, 60 s.", "",
             "| actor | case | arrived | goal distance (m) | path (m) | displacement (m) | "
             "command [vx, wz] | vx / wz (m) |", "|---|---|---|---|---|---|---|---|"]
    for name, r in res["actors"].items():
        for k, c in r["trainer"].items():
            lines.append(f"| {name} | trainer k = {k} | {c['arrived']}/{c['uavs']} | {_row(c['misses'])} |")
        b = r["bench_scene1"]
        misses = [m for t in b for m in t["misses"]]
        anc = np.mean([t["anc"] for t in b])
        lines.append(f"| {name} | bench scene 1 ({len(b)} trials, ANC {anc:.2f}) | "
                     f"{sum(t['arrived'] for t in b)}/{sum(t['uavs'] for t in b)} | {_row(misses)} |")
    (HERE / "goal_orbit.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
