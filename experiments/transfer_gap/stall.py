"""What a UAV that stalls far from its goal asks for: the shipped actor's mean action over its last 10 s.

    python experiments/transfer_gap/stall.py [--scene scene3] [--uav 5] [--seeds 4] [--method cacda-crl]
        -> experiments/transfer_gap/stall.json, stall.md

arrivals_per_uav_gstart-1090.md: scene 3's UAV 5 misses its goal in 9 of 20 bench trials, ending 8.9 m
from it without moving in the last 10 s, in the trainer too. This flies the scene in the bench's
PettingZoo env (the bench's observation, §4.1's height noise, the scene's time limit) with the shipped
actor's mean action for seeds 0..N-1 and reports, for one UAV, whether it arrived, where it ended, its
goal in its body frame at the end, and the mean commanded forward speed and yaw rate over its last 10 s
(100 policy steps): a stall with both near zero is a fixed point of the mean action (its forward speed
cannot go below 0, eq. 6), not a UAV held against an obstacle.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from cacda_bench import parallel_env
from cacda_bench.errors import UserInputError
from cacda_bench.model.scene import load_scene
from cacda_bench.policies.learned import LearnedPolicy

HERE = Path(__file__).resolve().parent
LAST = 100  # policy steps: the last 10 s


def fly(pol: LearnedPolicy, scene: str, uav: int, seed: int) -> dict:
    env = parallel_env(scene=scene)
    obs, infos = env.reset(seed=seed)
    name = env.possible_agents[uav - 1]
    acts: list[np.ndarray] = []
    goal, pos, arrived = obs[name]["goal"], infos[name]["position"][:2], False
    while env.agents:
        a = pol.act([obs[g] for g in env.agents])
        act = {g: a[i] for i, g in enumerate(env.agents)}
        if name in act:
            acts.append(act[name])
            goal = obs[name]["goal"]
        obs, _, _, _, infos = env.step(act)
        if name in infos:  # the step a UAV arrives on is its last in the env
            pos, arrived = infos[name]["position"][:2], bool(infos[name]["arrived"])
    last = np.array(acts[-LAST:])
    return {"seed": seed, "arrived": arrived,
            "steps": len(acts), "end": [round(float(v), 2) for v in pos],
            "goal_body": [round(float(v), 2) for v in goal],
            "goal_distance": round(math.hypot(*goal), 2),
            "goal_bearing_deg": round(math.degrees(math.atan2(goal[1], goal[0])), 1),
            "vx_last10s": round(float(last[:, 0].mean()), 4),
            "wz_last10s": round(float(last[:, 1].mean()), 4)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default="scene3")
    ap.add_argument("--uav", type=int, default=5, help="1-based, as the scene files and the reports count")
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--method", default="cacda-crl")
    args = ap.parse_args()
    if args.seeds < 1:
        ap.error(f"--seeds {args.seeds}: expected at least 1")
    try:
        pol = LearnedPolicy(args.method)
        n = load_scene(args.scene).n_uavs
    except UserInputError as exc:
        ap.error(str(exc))
    if not 1 <= args.uav <= n:
        ap.error(f"--uav {args.uav}: {args.scene} has UAVs 1..{n}")
    rows = [fly(pol, args.scene, args.uav, s) for s in range(args.seeds)]
    command = (f"python experiments/transfer_gap/stall.py --scene {args.scene} --uav {args.uav} "
               f"--seeds {args.seeds} --method {args.method}")
    res = {"command": command, "policy": {"path": pol.info["path"], "sha256": pol.info["sha256"]},
           "rows": rows}
    (HERE / "stall.json").write_text(json.dumps(res, indent=1) + "\n")
    lines = ["# A stalled UAV's mean action", "", f"`{command}`: `{pol.info['path']}` (sha256 "
             f"{pol.info['sha256'][:12]}), the bench's env, mean action; UAV {args.uav} of {args.scene}. "
             "Goal: in the UAV's body frame at its last step (x forward, y left), bearing + to the left. "
             "Commands: means over its last 10 s.", "",
             "| seed | arrived | steps flown | ends at (m) | goal distance (m) | goal bearing (deg) "
             "| vx (m/s) | wz (rad/s) |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        lines.append(f"| {r['seed']} | {'yes' if r['arrived'] else 'no'} | {r['steps']} | "
                     f"({r['end'][0]}, {r['end'][1]}) | {r['goal_distance']} | {r['goal_bearing_deg']} | "
                     f"{r['vx_last10s']:.3f} | {r['wz_last10s']:.3f} |")
    (HERE / "stall.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
