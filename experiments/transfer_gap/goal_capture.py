"""Does the actor capture a goal close by, or circle it? A map over the goal's distance and bearing.

    python experiments/transfer_gap/goal_capture.py --policy FILE [FILE ...] [--range none|R]
        [--seconds 30] [--name NAME]
        -> experiments/transfer_gap/goal_capture[_NAME].json, goal_capture[_NAME].md

arrivals_per_uav_mover1-1000.md: scene 2's UAVs that miss their goals circle them 1-2.5 m away, in
the trainer as on the bench. Here, in the 2-D trainer (world_lag motion, ring visibility, the mean
action unless --sample, no obstacles), each UAV starts at rest with its goal at distance d (1, 1.5,
2, 3, 5 m) and bearing b (eight, 45 deg apart, 0 = straight ahead, 90 = left), and one other UAV
stands still at its own goal (it has arrived: seen by LiDAR within 5 m and as the nearest neighbour
of eq. 5) at distance D (3, 5, 10, 30 m) from the start, in one of four directions (ahead, left,
behind, right). Every (d, b) cell flies every one of those 16 neighbour placements for --seconds
(one trainer episode per placement, its 40 pairs side by side); each pair stands 200 m from every
other, so each UAV's nearest neighbour is its own partner. Reported: the share of UAVs that arrive
(d_g = 0.5 m, Table 1) and of those that end circling (arrivals_per_uav.py's test: >= 2 m flown in
the last 10 s for a net displacement of at most a quarter of that, ending within 3 m of the goal),
and the median arrival time.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np
import torch

from cacda_bench.model.scene import UavSpec, load_scene
from cacda_bench.policies.files import read_checkpoint
from cacda_bench.policies.learned import LearnedPolicy
from cacda_bench.train.sim2d import ARRIVED, Sim2D, Sim2DConfig
from cacda_bench.train.trainer import mean_actions

sys.path.insert(0, str(Path(__file__).resolve().parent))
from arrivals_per_uav import TAIL, is_orbit, parse_range  # the same orbit test and range values

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
DT = 0.1  # s, the policy period
DISTANCES = (1.0, 1.5, 2.0, 3.0, 5.0)  # m, start to goal
BEARINGS = (0, 45, 90, 135, 180, -135, -90, -45)  # deg, CCW from the start heading
PARTNER_DISTANCES = (3.0, 5.0, 10.0, 30.0)  # m, start to the standing UAV
PARTNER_BEARINGS = (0, 90, 180, -90)  # deg
SPACING = 200.0  # m between pairs


def _shown(p: Path) -> str:
    p = p.resolve()
    return str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(p)


def _polar(r: float, deg: float) -> np.ndarray:
    a = math.radians(deg)
    return np.array([r * math.cos(a), r * math.sin(a)])


def fly(policy: LearnedPolicy, comm_range: float | None, seconds: float, sigma: float = 0.0,
        goal_floor: float = 0.0) -> list[dict]:
    """Every (d, b) cell with every partner placement: per placement, one trainer episode of 2 x 40 UAVs;
    with sigma > 0 every action sampled about the mean as in training (the simulator clips it); with
    goal_floor > 0 the actor sees each goal at least that far in its own direction."""
    out = []
    rng = np.random.default_rng(0)
    for pd in PARTNER_DISTANCES:
        for pb in PARTNER_BEARINGS:
            out += _fly_placement(policy, comm_range, seconds, pd, pb, sigma, rng, goal_floor)
    return out


def _fly_placement(policy: LearnedPolicy, comm_range: float | None, seconds: float, pd: float,
                   pb: float, sigma: float, rng: np.random.Generator, goal_floor: float) -> list[dict]:
    cells = [(d, b) for d in DISTANCES for b in BEARINGS]
    uavs = []
    for k, (d, b) in enumerate(cells):
        o = np.array([SPACING * (k % 8), SPACING * (k // 8)])
        g = o + _polar(d, b)
        p = o + _polar(pd, pb)
        uavs.append(UavSpec(start=(float(o[0]), float(o[1])), goal=(float(g[0]), float(g[1])), yaw=0.0))
        uavs.append(UavSpec(start=(float(p[0]), float(p[1])), goal=(float(p[0]), float(p[1])), yaw=0.0))
    scene = dataclasses.replace(load_scene("scene1"), name="goalcapture", uavs=tuple(uavs), obstacles=(),
                                dynamic_obstacles=(), time_limit=seconds)
    steps = round(seconds / DT)
    sim = Sim2D(Sim2DConfig(n_envs=1, lidar=True, comm=policy.comm, comm_range=comm_range,
                            goal_floor=goal_floor,
                            motion="world_lag", visibility="ring", max_steps=steps, collision_terminal=False,
                            seed=0), scene=scene)
    movers = np.arange(0, len(uavs), 2)
    track = [sim.pos[0, movers].copy()]
    arrival = np.full(len(movers), np.nan)
    while not sim.finished().all():
        act = mean_actions(policy.model, sim)
        if sigma > 0.0:
            act += sigma * rng.standard_normal(act.shape)
        sim.step(act)
        track.append(sim.pos[0, movers].copy())
        now = (sim.status[0, movers] == ARRIVED) & np.isnan(arrival)
        arrival[now] = float(sim.t[0]) * DT
    tr = np.array(track)
    goals = sim.env_goals[0, movers]
    out = []
    for k, (d, b) in enumerate(cells):
        tail = tr[-TAIL:, k]
        path = float(np.sum(np.hypot(*np.diff(tail, axis=0).T)))
        net = float(np.hypot(*(tail[-1] - tail[0])))
        final = float(np.hypot(*(tr[-1, k] - goals[k])))
        arrived = bool(np.isfinite(arrival[k]))
        out.append({"d": d, "b": b, "partner_d": pd, "partner_b": pb, "arrived": arrived,
                    "time": None if not arrived else round(float(arrival[k]), 1),
                    "orbit": (not arrived) and is_orbit(path, net, final), "final": round(final, 2),
                    "tail_path": round(path, 2), "tail_net": round(net, 2)})
    return out


def _cell(rows: list[dict]) -> str:
    a = np.mean([r["arrived"] for r in rows])
    o = np.mean([r["orbit"] for r in rows])
    return f"{a:.0%} / {o:.0%}"


def report(res: dict, cmd: str) -> str:
    lines = ["# Goal capture: arrive or circle?", "", f"`{cmd}`", "",
             __doc__.split("\n\n", 2)[2].strip().replace("\n", " "), ""]
    for name, r in res["actors"].items():
        rows = r["cells"]
        n = sum(x["arrived"] for x in rows)
        t = [x["time"] for x in rows if x["arrived"]]
        miss = [x for x in rows if not x["arrived"]]
        far = ""
        if miss:
            def med(k: str, miss: list[dict] = miss) -> float:
                return float(np.median([x[k] for x in miss]))
            far = (f"; the {len(miss)} that did not arrive end {med('final'):.1f} m from their goals "
                   f"(median), having flown {med('tail_path'):.1f} m in the last 10 s for "
                   f"{med('tail_net'):.1f} m net")
        how = f"sampled with sigma {r['sample']:g}" if r.get("sample") else "mean action"
        if r.get("goal_floor"):
            how += f", each goal seen at least {r['goal_floor']:g} m away in its direction"
        lines += [f"## `{name}` (neighbour range: {r['range'] or 'none'}; {how})", "",
                  f"All: {n}/{len(rows)} arrived, {sum(x['orbit'] for x in rows)} circling at the end, "
                  f"median arrival {np.median(t) if t else float('nan'):.1f} s{far}.", "",
                  "Arrived / circling, over the 16 partner placements, by the goal's start distance and "
                  "bearing:",
                  "", "| d (m) | " + " | ".join(f"b {b:+d}" for b in BEARINGS) + " |",
                  "|---|" + "---|" * len(BEARINGS)]
        for d in DISTANCES:
            lines.append(f"| {d:g} | " + " | ".join(_cell([x for x in rows if x["d"] == d and x["b"] == b])
                                                     for b in BEARINGS) + " |")
        lines += ["", "By the standing UAV's distance and direction (over the 40 goal cells):", "",
                  "| partner at | " + " | ".join(f"{pb:+d} deg" for pb in PARTNER_BEARINGS) + " |",
                  "|---|" + "---|" * len(PARTNER_BEARINGS)]
        for pd in PARTNER_DISTANCES:
            lines.append(f"| {pd:g} m | " + " | ".join(
                _cell([x for x in rows if x["partner_d"] == pd and x["partner_b"] == pb])
                for pb in PARTNER_BEARINGS) + " |")
        lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--policy", type=Path, nargs="+", required=True, help="learned policy files")
    ap.add_argument("--range", type=parse_range, default=None, dest="r", metavar="R",
                    help="the neighbour range to fly with ('none' or metres; default: each file's own)")
    ap.add_argument("--seconds", type=float, default=30.0)
    ap.add_argument("--sample", type=float, default=0.0, metavar="SIGMA",
                    help="sample every action about the mean with this sigma, as training does "
                         "(default: the mean action)")
    ap.add_argument("--goal-floor", type=float, default=0.0, metavar="F",
                    help="a probe: the actor sees each goal at least F m away in its own direction "
                         "(default 0: as it is)")
    ap.add_argument("--name", default="")
    args = ap.parse_args(argv)
    for p in args.policy:
        if not p.is_file():
            ap.error(f"--policy {p}: no such file")
    if not (math.isfinite(args.sample) and args.sample >= 0.0):
        ap.error(f"--sample {args.sample:g}: sigma must be >= 0 and finite")
    if not (math.isfinite(args.goal_floor) and args.goal_floor >= 0.0):
        ap.error(f"--goal-floor {args.goal_floor:g}: must be >= 0 m and finite")
    if not args.seconds > TAIL * DT:
        ap.error(f"--seconds {args.seconds:g}: must be more than the orbit test's {TAIL * DT:g} s")
    torch.set_num_threads(1)
    res: dict = {"seconds": args.seconds, "actors": {}}
    for p in args.policy:
        pol = LearnedPolicy(str(read_checkpoint(p)["method"]), p)
        r = args.r if args.r is not None else pol.comm_range
        # the floor the actor sees: the probe's, or its own trained one if that is farther (flooring twice
        # is flooring at the larger)
        floor = max(pol.goal_floor, args.goal_floor)
        res["actors"][_shown(p)] = {"range": r, "sample": args.sample, "goal_floor": floor,
                                    "cells": fly(pol, r, args.seconds, args.sample, floor)}
        print(_shown(p), sum(x["arrived"] for x in res["actors"][_shown(p)]["cells"]), flush=True)
    stem = "goal_capture" + (f"_{args.name}" if args.name else "")
    cmd = ("python experiments/transfer_gap/goal_capture.py --policy "
           + " ".join(_shown(p) for p in args.policy)
           + (f" --range {args.r:g}" if args.r is not None else "") + f" --seconds {args.seconds:g}"
           + (f" --sample {args.sample:g}" if args.sample else "")
           + (f" --goal-floor {args.goal_floor:g}" if args.goal_floor else "")
           + (f" --name {args.name}" if args.name else ""))
    (HERE / f"{stem}.json").write_text(json.dumps(res, indent=1) + "\n")
    (HERE / f"{stem}.md").write_text(report(res, cmd))
    print(report(res, cmd))
    return 0


if __name__ == "__main__":
    sys.exit(main())
