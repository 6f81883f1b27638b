"""Does the bench's LiDAR see in flight what the trainer's would see at the same poses?

    python experiments/transfer_gap/lidar_in_flight.py [--trials 1] [--scene stage2]
                                                       [--policy METHOD=FILE ...]
        -> experiments/transfer_gap/lidar_in_flight.json, lidar_in_flight.md

tests/test_adapters.py checks that the bench's observation equals the trainer's for the same
*level* poses. In flight the ring is carried by a tilting body: PX4 pitches and rolls the vehicle
to accelerate, and the beams of a body-fixed planar ring leave the horizontal plane, so thin
things (another UAV's 0.47 m hull) can drop out of a scan while tall obstacles stay. Here each
learned method flies the scene on the bench; at every policy instant the 512 policy beams the bench
read are compared with the trainer's caster (train/sim2d.py) at the bench's true horizontal poses
and headings. A trainer beam "sees a UAV" when it is shorter with the other UAVs present than
without them; such a beam is *missed* on the bench when the bench's reading is more than 0.3 m
longer. Obstacle beams are compared the same way. Split by the carrying UAV's tilt. Beside it,
the height geometry: the share of the other UAVs within the ring's range whose hull (the collision
box, ±0.055 m for the iris) does not span the height of this UAV's ring (its mount, 0.03 m above
the centre), i.e. that a level ring could not see at all, and the spread of the UAVs' altitudes
(the height PID holds §4.1's noisy altitude).

Beside the bench, the trainer's own ring model (Sim2DConfig(visibility="ring"), fitted in
cacda_bench/train/measured/visibility.json): the same policy flies one mean-action episode in the
2-D trainer (`world_lag` motion, `ring` visibility), and at every step the share of the UAV beams
of a full-visibility scan at the same poses that the ring scan misses (the same 0.3 m rule) is
what the model predicts the bench to miss.
"""

from __future__ import annotations

import argparse
import itertools
import json
import sys
from pathlib import Path

import numpy as np
import torch

from cacda_bench.model.builder import uav_prefix
from cacda_bench.policies.learned import METHODS, LearnedPolicy, policy_arg, shipped_policies
from cacda_bench.sim.bench import Bench
from cacda_bench.task.observation import LIDAR_RANGE
from cacda_bench.train.sim2d import ACTIVE, Sim2D, Sim2DConfig, _squares, cast
from cacda_bench.train.trainer import mean_actions

HERE = Path(__file__).resolve().parent
MISS = 0.3  # m
TILT_BINS = (0.0, 2.0, 5.0, 90.0)  # deg


def tilts(bench: Bench) -> np.ndarray:
    q = bench.sim.data.qpos[bench.sim._quat_idx]
    return np.degrees(np.arccos(np.clip(1.0 - 2.0 * (q[:, 1] ** 2 + q[:, 2] ** 2), -1.0, 1.0)))


def trainer_scans(sim: Sim2D, xy: np.ndarray, yaw: np.ndarray, with_uavs: bool) -> np.ndarray:
    n = len(xy)
    sq = np.empty((n, 4, 2))
    _squares(xy if with_uavs else xy + 1e6, yaw, sq)
    out = np.empty((n, len(sim.angles)))
    buf = np.empty(len(sim.angles))
    for i in range(n):
        cast(
            xy[i, 0],
            xy[i, 1],
            yaw[i],
            sim.angles,
            LIDAR_RANGE,
            sim.kind,
            sim.circ,
            sim.verts,
            sim.start,
            sim.bound,
            sq,
            i,
            buf,
        )
        out[i] = buf
    return out


def ring_model_misses(policy: LearnedPolicy, scene: str) -> dict[str, float]:
    """One mean-action episode in the trainer's world_lag/ring model: UAV beams a full-visibility
    scan at the same poses has, and the ring scan missed; the rings' tilt."""
    sim = Sim2D(Sim2DConfig(scene=scene, n_envs=1, comm=policy.comm, comm_range=policy.comm_range,
                            motion="world_lag", visibility="ring"))
    beams = missed = 0
    tilt: list[float] = []
    while not sim.finished().all():
        sim.step(mean_actions(policy.model, sim))
        live = np.flatnonzero(sim.status[0] == ACTIVE)
        if not len(live):
            continue
        xy, yaw = sim.pos[0].copy(), sim.yaw[0].copy()
        full, bare = trainer_scans(sim, xy, yaw, True), trainer_scans(sim, xy, yaw, False)
        uav = (full < bare - 1e-6)[live]
        beams += int(uav.sum())
        missed += int((uav & (sim.lidar[0, live, -1] > full[live] + MISS)).sum())
        tilt += np.degrees(np.arctan(np.hypot(*sim.slope[0, live].T))).tolist()
    return {"uav_beams": beams, "uav_missed_share": missed / max(1, beams),
            "tilt_median_deg": float(np.median(tilt)), "tilt_p90_deg": float(np.percentile(tilt, 90))}


def fly(method: str, path: Path | None, scene: str, seed: int) -> dict[str, list[float]]:
    from cacda_bench.eval.runner import make_policy

    bench = Bench(scene)
    sim = Sim2D(Sim2DConfig(scene=scene, n_envs=1, lidar=True))
    policy = make_policy(method, bench, str(path) if path else None)
    assert isinstance(policy, LearnedPolicy)
    bench.reset(seed)
    ring_dz = float(bench.lidar._origin_body[2])
    hull = bench.sim.model.geom(f"{uav_prefix(0)}hull")
    half_h = float(hull.size[2])
    rows: dict[str, list[float]] = {
        "out_of_plane": [],
        "altitude_spread": [],
        "tilt": [],
        "uav_beams": [],
        "uav_missed": [],
        "obstacle_beams": [],
        "obstacle_missed": [],
    }
    while not bench.done():
        bench.step(policy.act([bench.observation(i) for i in range(bench.n)]))
        pos = bench.sim.positions()
        xy, yaw = pos[:, :2].copy(), bench.sim.yaws().copy()
        rows["altitude_spread"].append(
            float(np.std(pos[~bench.arrived, 2])) if (~bench.arrived).sum() > 1 else 0.0
        )
        got = bench._lidar_stack[:, -1].astype(float)
        full, bare = trainer_scans(sim, xy, yaw, True), trainer_scans(sim, xy, yaw, False)
        uav = full < bare - 1e-6
        obst = ~uav & (full < LIDAR_RANGE - 1e-6)
        missed = got > full + MISS
        for i in np.flatnonzero(~bench.arrived):
            near = np.hypot(*(xy - xy[i]).T) < LIDAR_RANGE
            near[i] = False
            if near.any():
                dz = pos[near, 2] - (pos[i, 2] + ring_dz)
                rows["out_of_plane"].append(float(np.mean(np.abs(dz) > half_h)))
            rows["tilt"].append(float(tilts(bench)[i]))
            rows["uav_beams"].append(float(uav[i].sum()))
            rows["uav_missed"].append(float((uav[i] & missed[i]).sum()))
            rows["obstacle_beams"].append(float(obst[i].sum()))
            rows["obstacle_missed"].append(float((obst[i] & missed[i]).sum()))
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--trials", type=int, default=1)
    ap.add_argument("--scene", default="stage2")
    ap.add_argument("--policy", nargs="*", default=[], type=policy_arg, metavar="METHOD=FILE")
    ap.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS)
    args = ap.parse_args(argv)
    files: dict[str, Path] = dict(args.policy)
    torch.set_num_threads(1)
    res: dict[str, dict] = {}
    for m, pol in shipped_policies(args.methods, files, log=lambda msg: print(msg, file=sys.stderr)).items():
        rows: dict[str, list[float]] = {}
        for s in range(args.trials):
            for k, v in fly(m, files.get(m), args.scene, s).items():
                rows.setdefault(k, []).extend(v)
        a = {k: np.array(v) for k, v in rows.items()}
        bins = []
        for lo, hi in itertools.pairwise(TILT_BINS):
            sel = (a["tilt"] >= lo) & (a["tilt"] < hi)
            ub, ob = a["uav_beams"][sel].sum(), a["obstacle_beams"][sel].sum()
            bins.append(
                {
                    "tilt_deg": [lo, hi],
                    "uav_scans": int(sel.sum()),
                    "uav_beams": int(ub),
                    "uav_missed_share": float(a["uav_missed"][sel].sum() / ub) if ub else None,
                    "obstacle_beams": int(ob),
                    "obstacle_missed_share": float(a["obstacle_missed"][sel].sum() / ob) if ob else None,
                }
            )
        res[m] = {
            "policy": pol.info,
            "tilt_median_deg": float(np.median(a["tilt"])),
            "tilt_p90_deg": float(np.percentile(a["tilt"], 90)),
            "out_of_plane_share": float(np.mean(a["out_of_plane"])),
            "altitude_spread_median_m": float(np.median(a["altitude_spread"])),
            "bins": bins,
            "uav_missed_share": float(a["uav_missed"].sum() / max(1.0, a["uav_beams"].sum())),
            "obstacle_missed_share": float(a["obstacle_missed"].sum() / max(1.0, a["obstacle_beams"].sum())),
            "trainer_ring_model": ring_model_misses(pol, args.scene),
        }
        print(m, json.dumps({k: v for k, v in res[m].items() if k != "policy"}), flush=True)
    cmd = "python experiments/transfer_gap/lidar_in_flight.py " + " ".join(
        argv if argv is not None else sys.argv[1:]
    )
    (HERE / "lidar_in_flight.json").write_text(
        json.dumps({"command": cmd.strip(), "scene": args.scene, "results": res}, indent=2) + "\n"
    )
    lines = [
        f"# The bench's LiDAR in flight against the trainer's at the same poses (`{args.scene}`)",
        "",
        f"`{cmd.strip()}`: {args.trials} trial(s) per method, every policy instant of every UAV "
        f"still flying. A beam is missed when the bench reads > {MISS} m beyond the trainer.",
        "",
        "| method | tilt median / p90 | altitude spread (std over UAVs), median | nearby UAVs out of "
        "the ring's plane | UAV beams missed | obstacle beams missed | "
        + " | ".join(f"UAV beams missed at tilt {lo:g}-{hi:g}°" for lo, hi in itertools.pairwise(TILT_BINS))
        + " | trainer's ring model: UAV beams missed, tilt median / p90 |",
        "|---|---|---|---|---|---|" + "---|" * len(TILT_BINS),
    ]

    def pct(x: float | None) -> str:
        return "–" if x is None else f"{100 * x:.0f} %"

    for m, r in res.items():
        rm = r["trainer_ring_model"]
        lines.append(
            f"| {m} | {r['tilt_median_deg']:.1f}° / {r['tilt_p90_deg']:.1f}° "
            f"| {100 * r['altitude_spread_median_m']:.1f} cm | {pct(r['out_of_plane_share'])} "
            f"| {pct(r['uav_missed_share'])} "
            f"| {pct(r['obstacle_missed_share'])} | "
            + " | ".join(f"{pct(b['uav_missed_share'])} of {b['uav_beams']}" for b in r["bins"])
            + f" | {pct(rm['uav_missed_share'])} of {rm['uav_beams']}, "
            f"{rm['tilt_median_deg']:.1f}° / {rm['tilt_p90_deg']:.1f}° |"
        )
    lines += [
        "",
        "Policies: " + "; ".join(f"{m} sha256 {r['policy']['sha256'][:12]}" for m, r in res.items()),
    ]
    (HERE / "lidar_in_flight.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
