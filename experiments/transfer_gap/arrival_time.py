"""Where CACDA-CRL's arrival time goes: the detour, the speed the policy asks for, the speed flown.

    python experiments/transfer_gap/arrival_time.py [--trials 5] [--scenes scene1 scene2 scene3]
        [--methods cacda-crl nh-orca] [--name NAME]
        -> experiments/transfer_gap/arrival_time[_NAME].json, arrival_time[_NAME].md

Table 5's time is the mean arrival time of the UAVs that arrive. For each of them this splits it as

    time = (D - d_g) / v_max  x  detour  x  v_max / v_cmd  x  v_cmd / v_flown

with D the straight start-goal distance, d_g = 0.5 m (the arrival radius), v_max = 1 m/s (§3.3.2),
detour = path flown / (D - d_g), v_cmd the mean commanded forward speed vx until arrival (what the
policy asks for) and v_flown = path / time (what the vehicle flies). Each UAV's product equals its
time up to the arrival's 0.1 s sampling. On the bench (eval's seeded trials, §4.1's height noise, the
shipped policies) and, for the learned methods, in the 2-D trainer flying the same scene (world_lag /
ring, mean action, one episode): if the trainer's time matches the bench's, the time is the policy's,
not a transfer gap; if v_cmd is well below v_max, the policy chooses to fly slowly; if v_flown is well
below v_cmd, the vehicle does not fly what it is told.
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
from cacda_bench.policies.orca import NhOrcaPolicy
from cacda_bench.sim.bench import BenchConfig
from cacda_bench.train.sim2d import ARRIVED, Sim2D, Sim2DConfig
from cacda_bench.train.trainer import mean_actions

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "table5"))
from compare import PAPER  # noqa: E402  (Table 5's values)

DT = 0.1  # s, the policy period (tracks and the trainer step)
D_G = 0.5  # m, the arrival radius (Table 1)
V_MAX = 1.0  # m/s (§3.3.2)


def _per_uav(track: np.ndarray, cmd: np.ndarray, start: np.ndarray, goal: np.ndarray,
             t_arr: float) -> dict:
    """One arrived UAV: (T, 2) positions and (T, 2) commands at DT from t = 0, arrival at t_arr."""
    k = max(1, round(t_arr / DT))
    path = float(np.sum(np.linalg.norm(np.diff(track[:k + 1], axis=0), axis=1)))
    ideal = float(np.linalg.norm(goal - start)) - D_G
    return {"time": t_arr, "ideal": ideal / V_MAX, "detour": path / ideal,
            "v_cmd": float(np.mean(cmd[:k, 0])), "v_flown": path / t_arr}


def bench_case(method: str, scene: str, seed: int, policy: LearnedPolicy | None = None) -> list[dict]:
    """One eval trial with every policy command recorded; `policy`: a learned method's loaded actor
    (else a fresh NH-ORCA)."""
    pol = policy or NhOrcaPolicy(load_scene(scene), dt=BenchConfig().timing.policy_dt)
    cmds: list[np.ndarray] = []
    act = pol.act

    def recording(*args: object, **kwargs: object) -> np.ndarray:
        a = np.asarray(act(*args, **kwargs))  # type: ignore[arg-type]
        cmds.append(a.copy())
        return a

    pol.act = recording  # type: ignore[method-assign]
    try:
        o = run_trial(TrialSpec(scene, method, seed, seed), policy=pol)
    finally:
        del pol.act  # the instance's own method again
    sc = load_scene(scene)
    t_arr = np.array(o.metrics["arrival_times"], dtype=float)
    cmd = np.array(cmds)
    return [_per_uav(o.tracks[:, i], cmd[:, i], np.array(u.start), np.array(u.goal), float(t_arr[i]))
            for i, u in enumerate(sc.uavs) if np.isfinite(t_arr[i])]


def trainer_case(policy: LearnedPolicy, scene: str) -> list[dict]:
    sc = load_scene(scene)
    sim = Sim2D(Sim2DConfig(n_envs=1, lidar=True, comm=policy.comm, comm_range=policy.comm_range,
                            motion="world_lag", visibility="ring", max_steps=round(sc.time_limit / DT),
                            collision_terminal=False), scene=sc)
    pos, cmds = [sim.pos[0].copy()], []
    t_arr = np.full(sim.N, np.nan)
    while not sim.finished().all():
        a = mean_actions(policy.model, sim)
        cmds.append(a[0].copy())
        sim.step(a)
        pos.append(sim.pos[0].copy())
        newly = (sim.status[0] == ARRIVED) & np.isnan(t_arr)
        t_arr[newly] = len(cmds) * DT
    track, cmd = np.array(pos), np.array(cmds)
    return [_per_uav(track[:, i], cmd[:, i], sim.starts[i], sim.env_goals[0, i], float(t_arr[i]))
            for i in range(sim.N) if np.isfinite(t_arr[i])]


def _summary(rows: list[dict], uavs: int) -> dict:
    s: dict[str, float] = {"arrived": len(rows), "uavs": uavs}
    for k in ("time", "ideal", "detour", "v_cmd", "v_flown"):
        s[k] = float(np.mean([r[k] for r in rows])) if rows else float("nan")
    return s


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trials", type=int, default=5)
    ap.add_argument("--scenes", nargs="+", default=["scene1", "scene2", "scene3"])
    ap.add_argument("--methods", nargs="+", default=["cacda-crl", "nh-orca"])
    ap.add_argument("--name", default="", help="suffix of the output files (default: none)")
    args = ap.parse_args()
    if args.trials < 1:
        ap.error(f"--trials {args.trials}: expected at least 1")
    stem = "arrival_time" + (f"_{args.name}" if args.name else "")
    command = " ".join(["python experiments/transfer_gap/arrival_time.py", *sys.argv[1:]])
    res: dict = {"trials": args.trials, "policies": {}, "cases": []}
    for m in args.methods:
        pol = LearnedPolicy(m) if m != "nh-orca" else None
        if pol is not None:
            res["policies"][m] = {"path": pol.info["path"], "sha256": pol.info["sha256"]}
        for scene in args.scenes:
            n = load_scene(scene).n_uavs
            rows = [r for s in range(args.trials) for r in bench_case(m, scene, s, pol)]
            res["cases"].append({"method": m, "scene": scene, "where": f"bench ({args.trials} trials)",
                                 **_summary(rows, n * args.trials)})
            if pol is not None:
                res["cases"].append({"method": m, "scene": scene, "where": "trainer (1 episode)",
                                     **_summary(trainer_case(pol, scene), n)})
            print(res["cases"][-1], flush=True)
    (HERE / f"{stem}.json").write_text(json.dumps(res, indent=1) + "\n")
    lines = ["# Where the arrival time goes", "",
             f"`{command}` (the shipped "
             "policies: " + ", ".join(f"{m} `{p['path']}`" for m, p in res["policies"].items()) + ").",
             "Means over the UAVs that arrived: time = ideal x detour x v_max / v_cmd x v_cmd / v_flown "
             f"(ideal = (D - d_g) / v_max, d_g = {D_G} m, v_max = {V_MAX} m/s; v_cmd = mean commanded vx "
             "until arrival; v_flown = path / time).", "",
             "| method | scene | where | arrived | time (s) | paper (s) | ideal (s) | detour | v_cmd (m/s) "
             "| v_flown (m/s) | v_flown / v_cmd |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in res["cases"]:
        p = (PAPER[c["scene"]].get(c["method"]) or (None, (None,)))[1][0]
        lines.append(f"| {c['method']} | {c['scene']} | {c['where']} | {c['arrived']}/{c['uavs']} | "
                     f"{c['time']:.2f} | {p if p is not None else '–'} | {c['ideal']:.2f} | "
                     f"{c['detour']:.2f} | {c['v_cmd']:.2f} | {c['v_flown']:.2f} | "
                     f"{c['v_flown'] / c['v_cmd']:.2f} |")
    (HERE / f"{stem}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
