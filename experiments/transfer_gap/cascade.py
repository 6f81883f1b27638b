"""Where the bench's extra collisions come from: first contacts versus knock-on ones.

    python experiments/transfer_gap/cascade.py [--trials 3] [--episodes 8] [--jitter 0.1] [--scene stage2]
                                               [--policy METHOD=FILE ...]
        -> experiments/transfer_gap/cascade.json, cascade.md

--policy flies FILE for METHOD instead of its shipped policy (e.g. a policy file taken from git
while a resumed run has removed its selected.pt).

compare.py found DRL and PPO-NC colliding more on the bench than in the 2-D trainer in the
stage-2 scene. The two count a collision differently after it happens: the trainer ends a
collided UAV's episode and parks it out of the scene (Long et al.), the bench lets it fly on (as a
real flight would). This script separates the two effects.

Trainer, per UAV, mean action, in both motion models (train/sim2d.py: `unicycle`, which the
policies trained in, and `world_lag`, closer to the bench): (a) Long et al.'s terminal collisions
(compare.py's number); (b) with `collision_terminal=False`, UAVs flying on as on the bench,
counting a UAV as collided if it was ever inside eq. 9's radius. compare.py flies one
deterministic episode, whose outcome a small change can flip; here --episodes episodes, the first
from Table 3's starts and the others from starts moved by N(0, --jitter) (ours).
Bench, per UAV over --trials seeded trials: a UAV's first collision event is *primary* when no
party of that event had collided before it, *knock-on* otherwise (it involves a UAV that has
collided already, which the trainer would have parked). The primary share is the like-for-like
number for (a); all collided UAVs for (b).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch

from cacda_bench.policies.learned import METHODS, LearnedPolicy, policy_arg, shipped_policies
from cacda_bench.sim.bench import Bench
from cacda_bench.train.sim2d import ARRIVED, COLLIDED, MOTIONS, Sim2D, Sim2DConfig
from cacda_bench.train.trainer import mean_actions

HERE = Path(__file__).resolve().parent
KINDS = ("uav_uav", "uav_obstacle")


def trainer_rates(policy: LearnedPolicy, scene: str, terminal: bool, motion: str, episodes: int,
                  jitter: float, visibility: str = "full", scale: float = 1.0) -> dict:
    """Mean-action episodes in the 2-D trainer: the first from Table 3's starts (compare.py's), the
    others with every start moved by N(0, jitter) m (seeded), sampling the spread of outcomes that
    one deterministic episode hides. Per-UAV-episode outcomes and each UAV's closest approach to
    another UAV while it was active (m, centre to centre). `scale` scales an obstacle-free scene's
    starts and goals (Sim2DConfig.scale), jitter included."""
    out: dict[str, list] = {"collided": [], "arrived_clean": [], "closest_uav": []}
    for ep in range(episodes):
        sim = Sim2D(Sim2DConfig(scene=scene, n_envs=1, lidar=True, comm=policy.comm,
                                comm_range=policy.comm_range,
                                collision_terminal=terminal, motion=motion, visibility=visibility, seed=ep,
                                scale=(scale, scale)))
        if ep:
            sim.starts = sim.starts + np.random.default_rng(ep).normal(0.0, jitter, sim.starts.shape)
            sim.reset_env(0)
        ever = np.zeros(sim.N, dtype=bool)
        closest = np.full(sim.N, np.inf)
        r_c = sim.rew_cfg[3]
        while not sim.finished().all():
            acted = sim.step(mean_actions(policy.model, sim))
            ever |= (acted & (sim.terms[:, :, 1] == r_c))[0]
            closest = np.where(acted[0], np.minimum(closest, _uav_distances(sim.pos[0]).min(axis=1)), closest)
        collided = ever if not terminal else sim.status[0] == COLLIDED
        out["collided"] += collided.astype(int).tolist()
        out["arrived_clean"] += ((sim.status[0] == ARRIVED) & ~collided).astype(int).tolist()
        out["closest_uav"] += closest.round(3).tolist()
    return out


def _uav_distances(xy: np.ndarray) -> np.ndarray:
    d = np.hypot(xy[:, None, 0] - xy[None, :, 0], xy[:, None, 1] - xy[None, :, 1])
    np.fill_diagonal(d, np.inf)
    return d


def bench_trial(method: str, path: Path | None, scene: str, seed: int) -> dict:
    """One seeded bench trial: each UAV's first event, classified primary / knock-on."""
    from cacda_bench.eval.runner import make_policy

    bench = Bench(scene)
    policy = make_policy(method, bench, str(path) if path else None)
    assert isinstance(policy, LearnedPolicy)
    bench.reset(seed)
    while not bench.done():
        bench.step(policy.act([bench.observation(i) for i in range(bench.n)]))
    first: dict[int, tuple[float, str, bool]] = {}  # uav -> (time, kind, primary)
    hit: set[int] = set()
    for ev in sorted((e for e in bench.monitor.events if e.kind in KINDS), key=lambda e: e.time):
        parties = {ev.uav} | ({ev.other} if ev.kind == "uav_uav" else set())
        primary = not (parties & hit)
        for p in parties:
            if p not in first:
                first[p] = (ev.time, ev.kind, primary)
        hit |= parties
    # the same flight checked only at the policy instants (10 Hz), as the trainer checks
    times, track = bench.tracks()
    phase = times / bench.config.timing.policy_dt
    at_policy = np.abs(phase - np.round(phase)) < 1e-6
    r_s = bench.config.r_s
    hit10 = np.zeros(bench.n, dtype=bool)
    closest = np.full(bench.n, np.inf)
    dyn = np.array(bench.dyn_track)
    arrival = np.where(np.isnan(bench.arrival_times), np.inf, bench.arrival_times)
    for k in np.flatnonzero(at_policy):
        xy = track[k, :, :2]
        d = _uav_distances(xy)
        active = times[k] < arrival  # the trainer checks a UAV until it has arrived
        closest = np.where(active, np.minimum(closest, d.min(axis=1)), closest)
        od = bench.monitor.obstacle_distances(xy, dyn[k])
        hit10 |= active & ((d.min(axis=1) <= 2 * r_s) | (od.min(axis=1, initial=np.inf) <= r_s))
    out = []
    for i in range(bench.n):
        f = first.get(i)
        out.append({"collided": f is not None, "primary": bool(f and f[2]),
                    "first_time": f[0] if f else None, "first_kind": f[1] if f else None,
                    "arrived_clean": bool(bench.arrived[i]) and f is None,
                    "collided_10hz": bool(hit10[i]), "closest_uav_10hz": round(float(closest[i]), 3)})
    return {"seed": seed, "uavs": out}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=3)
    ap.add_argument("--scene", default="stage2")
    ap.add_argument("--episodes", type=int, default=8,
                    help="trainer episodes per setting (the first unperturbed)")
    ap.add_argument("--jitter", type=float, default=0.1,
                    help="m, std of the start perturbation of the other trainer episodes")
    ap.add_argument("--policy", nargs="*", default=[], type=policy_arg, metavar="METHOD=FILE")
    args = ap.parse_args(argv)
    files: dict[str, Path] = dict(args.policy)
    torch.set_num_threads(1)
    res: dict[str, dict] = {}
    for m, pol in shipped_policies(METHODS, files, log=lambda msg: print(msg, file=sys.stderr)).items():
        trials = [bench_trial(m, files.get(m), args.scene, s) for s in range(args.trials)]
        uavs = [u for t in trials for u in t["uavs"]]
        n = len(uavs)
        res[m] = {
            "policy": pol.info,
            **{f"trainer_{motion}_{'terminal' if term else 'fly_on'}":
               trainer_rates(pol, args.scene, term, motion, args.episodes, args.jitter)
               for motion in MOTIONS for term in (True, False)},
            "bench_trials": trials,
            "bench": {"collided": sum(u["collided"] for u in uavs) / n,
                      "primary": sum(u["primary"] for u in uavs) / n,
                      "arrived_clean": sum(u["arrived_clean"] for u in uavs) / n,
                      "first_kind_obstacle": sum(u["first_kind"] == "uav_obstacle" for u in uavs) / n,
                      "collided_10hz": sum(u["collided_10hz"] for u in uavs) / n,
                      "closest_uav_median": float(np.median([u["closest_uav_10hz"] for u in uavs]))},
        }
        print(m, res[m]["bench"], flush=True)
    cmd = "python experiments/transfer_gap/cascade.py " + " ".join(argv if argv is not None else sys.argv[1:])
    (HERE / "cascade.json").write_text(json.dumps({"command": cmd.strip(), "scene": args.scene,
                                                   "results": res}, indent=2) + "\n")
    lines = [f"# Bench collisions in `{args.scene}`: primary versus knock-on, and the motion model", "",
             f"`{cmd.strip()}`. Mean action. Trainer: {args.episodes} episodes per setting (the first "
             f"from Table 3's starts, the others with the starts moved by N(0, {args.jitter:g} m)); "
             f"bench: {args.trials} seeded trials. "
             "Shares of UAVs that collided (eq. 9). *Terminal*: a collision ends the UAV's episode "
             "(Long et al., how the policies trained); *flying on*: as on the bench. *Primary*: the "
             "bench's first events with no party that had collided before. Closest approach: median "
             "over UAVs of each one's smallest centre distance to another UAV before it arrived, at "
             "the policy instants. `unicycle` is the motion model the policies trained in, "
             "`world_lag` the one closer to the bench (experiments/transfer_lag/turn.md).", "",
             "| method | trainer `unicycle`, terminal | bench, primary | trainer `world_lag`, terminal "
             "| trainer `unicycle`, flying on | trainer `world_lag`, flying on | bench, all "
             "| bench, checked at 10 Hz | closest approach: `unicycle` / `world_lag` / bench "
             "| arrived clean: `unicycle` / `world_lag` (terminal) / bench |",
             "|---|---|---|---|---|---|---|---|---|---|"]

    def pct(x: float) -> str:
        return f"{100 * x:.0f} %"

    for m, r in res.items():
        tt, tf, b = r["trainer_unicycle_terminal"], r["trainer_unicycle_fly_on"], r["bench"]
        lt, lf = r["trainer_world_lag_terminal"], r["trainer_world_lag_fly_on"]
        lines.append(f"| {m} | {pct(np.mean(tt['collided']))} | {pct(b['primary'])} "
                     f"| {pct(np.mean(lt['collided']))} "
                     f"| {pct(np.mean(tf['collided']))} | {pct(np.mean(lf['collided']))} "
                     f"| {pct(b['collided'])} | {pct(b['collided_10hz'])} "
                     f"| {np.median(tf['closest_uav']):.2f} / {np.median(lf['closest_uav']):.2f} / "
                     f"{b['closest_uav_median']:.2f} m "
                     f"| {pct(np.mean(tt['arrived_clean']))} / {pct(np.mean(lt['arrived_clean']))} "
                     f"/ {pct(b['arrived_clean'])} |")
    lines += ["", "Bench: the first event of " + "; ".join(
        f"{m} {pct(r['bench']['first_kind_obstacle'])} of the UAVs was with an obstacle"
        for m, r in res.items()) + "."]
    lines += ["", "Policies: " + "; ".join(
        f"{m} `{Path(r['policy']['path']).name}`, sha256 {r['policy']['sha256'][:12]}, run at "
        f"{r['policy']['samples']:,} samples, selected at {r['policy']['selected']['samples']:,}"
        for m, r in res.items())]
    (HERE / "cascade.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
