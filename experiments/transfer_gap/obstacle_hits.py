"""Which obstacles do the learned actors hit in scenes 2 and 3, and does the trainer hit them too?

    python experiments/transfer_gap/obstacle_hits.py --policy FILE [FILE ...] [--trials 5]
        [--scenes scene2 scene3] [--name NAME]
        -> experiments/transfer_gap/obstacle_hits[_NAME].json, obstacle_hits[_NAME].md

experiments/curriculum/compare.md: every CRL actor of 2026-12-16 collides with obstacles 4-6 times per
trial in scenes 2 and 3 on the bench, while the stage-2 training scene's obstacle field is solved in
the trainer. Scenes 2 and 3 add two things the training scene has not: a moving cylinder (1 m/s) and,
in scene 3, shapes training never shows. So each actor (a learned policy file, mean action) flies each
scene

1. on the bench as eval flies it (--trials seeded trials, §4.1's height noise);
2. on the bench without the dynamic obstacle (the same seeds);
3. in the 2-D trainer (world_lag motion, ring visibility, as the runs train) without the dynamic
   obstacle, --trials episodes (the ring model's noise seeds 0..N-1), UAVs flying on after a
   contact as on the bench, for the scene's time limit; and (since 2026-12-17, when the trainer
   learned to move dynamic obstacles) with it, as case "trainer";

4. in the trainer, the stage-2 training scene itself with its twelve starts, goals and headings
   turned about the centre by each angle of --turns (the obstacles staying), 4 mean-action episodes
   each (ring noise seeds), collisions ending a UAV's episode as in training: does the actor avoid
   the obstacle field, or has it learned Table 3's one layout by heart?

and every eq. 9 UAV–obstacle event (R_s = 0.5 m, one per entry, counted by the bench's own
CollisionMonitor on every track at the policy period for the trainer, 50 Hz on the bench) is
attributed to its obstacle: the dynamic cylinder, or a static one by shape. Also the UAV–UAV
events and the arrivals within the time limit.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from collections import Counter
from pathlib import Path

import numpy as np
import torch

from cacda_bench.eval.runner import TrialSpec, run_trial
from cacda_bench.model.scene import SceneSpec, load_scene
from cacda_bench.policies.files import read_checkpoint
from cacda_bench.policies.learned import LearnedPolicy
from cacda_bench.sim.collisions import CollisionMonitor
from cacda_bench.train.sim2d import ARRIVED, COLLIDED, Sim2D, Sim2DConfig
from cacda_bench.train.trainer import mean_actions

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
DT = 0.1  # s, the policy period


def _shown(p: Path) -> str:
    p = p.resolve()
    return str(p.relative_to(ROOT)) if p.is_relative_to(ROOT) else str(p)


def obstacle_labels(scene: SceneSpec) -> list[str]:
    """One label per CollisionMonitor obstacle index: static ones by shape, then 'dynamic'."""
    out = []
    for k, o in enumerate(scene.obstacles):
        kind = type(o.shape).__name__.lower()
        out.append(f"{k}:{kind}")
    return out + ["dynamic"] * len(scene.dynamic_obstacles)


def _summary(events: list[dict], labels: list[str], arrived: int, uavs: int) -> dict:
    hits = Counter(labels[e["other"]] for e in events if e["kind"] == "uav_obstacle")
    return {"uav_obstacle": int(sum(hits.values())), "by_obstacle": dict(sorted(hits.items())),
            "uav_uav": int(sum(e["kind"] == "uav_uav" for e in events)),
            "arrived": arrived, "uavs": uavs}


def bench_case(policy: LearnedPolicy, scene: SceneSpec, seed: int) -> dict:
    o = run_trial(TrialSpec(scene, "cacda-crl", seed, seed), policy=policy)  # type: ignore[arg-type]
    arrived = int(np.sum(np.isfinite(np.array(o.metrics["arrival_times"], dtype=float))))
    return _summary(o.events, obstacle_labels(scene), arrived, scene.n_uavs)


def trainer_run(policy: LearnedPolicy, scene: SceneSpec, seed: int) -> tuple[list[dict], int]:
    """Case 3: the trainer's episode of `scene` (ring noise seed `seed`): its eq. 9 events, each with
    the UAV's distance to its own goal then ("goal_distance", m), and the UAVs arrived."""
    steps = round(scene.time_limit / DT)
    sim = Sim2D(Sim2DConfig(n_envs=1, lidar=True, comm=policy.comm, comm_range=policy.comm_range,
                            motion="world_lag", visibility="ring", max_steps=steps, collision_terminal=False,
                            seed=seed), scene=scene)
    mon = CollisionMonitor(scene)
    no_contact = np.zeros(scene.n_uavs, dtype=bool)

    def movers() -> np.ndarray:  # where the trainer has the scene's dynamic obstacles now
        return sim.movers.positions(sim.t * DT)[0, :sim.movers.fixed]

    events: list[dict] = []

    def update() -> None:
        mon.update(float(sim.t[0]) * DT, sim.pos[0], movers(), no_contact, no_contact)
        for e in mon.events[len(events):]:
            gd = float(np.hypot(*(sim.pos[0, e.uav] - sim.env_goals[0, e.uav])))
            events.append(dataclasses.asdict(e) | {"goal_distance": gd})

    update()
    while not sim.finished().all():
        sim.step(mean_actions(policy.model, sim))
        update()
    return events, int(np.sum(sim.status[0] == ARRIVED))


def trainer_case(policy: LearnedPolicy, scene: SceneSpec, seed: int) -> dict:
    events, arrived = trainer_run(policy, scene, seed)
    return _summary(events, obstacle_labels(scene), arrived, scene.n_uavs)


def turned(scene: SceneSpec, deg: float) -> SceneSpec:
    """The scene with its UAVs' starts, goals and headings turned by deg about the origin."""
    th = math.radians(deg)
    c, s = math.cos(th), math.sin(th)

    def rot(p: tuple[float, float]) -> tuple[float, float]:
        return (c * p[0] - s * p[1], s * p[0] + c * p[1])

    return dataclasses.replace(scene, uavs=tuple(dataclasses.replace(u, start=rot(u.start), goal=rot(u.goal),
                                                                     yaw=u.yaw + th) for u in scene.uavs))


def turned_case(policy: LearnedPolicy, deg: float) -> dict:
    sim = Sim2D(Sim2DConfig(n_envs=4, lidar=True, comm=policy.comm, comm_range=policy.comm_range,
                            motion="world_lag", visibility="ring", max_steps=1000, seed=1),
                scene=turned(load_scene("stage2"), deg))
    while not sim.finished().all():
        sim.step(mean_actions(policy.model, sim))
    return {"arrived": float(np.mean(sim.status == ARRIVED)),
            "collided": float(np.mean(sim.status == COLLIDED))}


def _total(cases: list[dict]) -> dict:
    by: Counter = Counter()
    for c in cases:
        by.update(c["by_obstacle"])
    return {"runs": len(cases), "uav_obstacle": float(np.mean([c["uav_obstacle"] for c in cases])),
            "uav_uav": float(np.mean([c["uav_uav"] for c in cases])),
            "arrived": sum(c["arrived"] for c in cases), "uavs": sum(c["uavs"] for c in cases),
            "by_obstacle": {k: v / len(cases) for k, v in sorted(by.items())}}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--policy", type=Path, nargs="+", required=True, help="learned policy files")
    ap.add_argument("--trials", type=int, default=5)
    ap.add_argument("--scenes", nargs="+", default=["scene2", "scene3"])
    ap.add_argument("--name", default="", help="suffix of the output files (obstacle_hits_NAME.*)")
    ap.add_argument("--turns", type=float, nargs="+", default=[0.0, 7.5, 15.0, 22.5],
                    help="degrees by which the stage-2 training scene's UAVs are turned (part 4)")
    args = ap.parse_args(argv)
    torch.set_num_threads(1)
    res: dict = {"trials": args.trials, "actors": {}, "turned": {}}
    for p in args.policy:
        pol = LearnedPolicy(str(read_checkpoint(p)["method"]), p)
        r: dict = {}
        for s in args.scenes:
            full = load_scene(s)
            static = dataclasses.replace(full, dynamic_obstacles=())
            r[s] = {"bench": _total([bench_case(pol, full, k) for k in range(args.trials)]),
                    "bench_static": _total([bench_case(pol, static, k) for k in range(args.trials)]),
                    "trainer_static": _total([trainer_case(pol, static, k) for k in range(args.trials)])}
            if full.dynamic_obstacles:
                r[s]["trainer"] = _total([trainer_case(pol, full, k) for k in range(args.trials)])
            print(_shown(p), s, json.dumps(r[s]), flush=True)
        res["actors"][_shown(p)] = r
        res["turned"][_shown(p)] = {f"{d:g}": turned_case(pol, d) for d in args.turns}
        print(_shown(p), "turned", json.dumps(res["turned"][_shown(p)]), flush=True)
    stem = "obstacle_hits" + (f"_{args.name}" if args.name else "")
    (HERE / f"{stem}.json").write_text(json.dumps(res, indent=2) + "\n")
    cmd = ("python experiments/transfer_gap/obstacle_hits.py --policy "
           + " ".join(_shown(p) for p in args.policy) + f" --trials {args.trials} --scenes "
           + " ".join(args.scenes) + " --turns " + " ".join(f"{d:g}" for d in args.turns)
           + (f" --name {args.name}" if args.name else ""))
    lines = ["# Which obstacles the learned actors hit in scenes 2-3, bench and trainer", "", f"`{cmd}`", "",
             "Per run (bench trial or trainer episode), mean action: eq. 9 events (R_s = 0.5 m, one per "
             "entry). \"static\": the scene without its moving cylinder. Trainer: world_lag / ring, UAVs fly "
             "on after a contact, the scene's time limit; \"trainer\": with the cylinder (since "
             "2026-12-17).", "",
             "| actor | scene | case | runs | UAV–obstacle | of which per obstacle | UAV–UAV | arrived |",
             "|---|---|---|---|---|---|---|---|"]
    for name, r in res["actors"].items():
        for s, cases in r.items():
            for case, c in cases.items():
                by = ", ".join(f"{k} {v:.1f}" for k, v in c["by_obstacle"].items()) or "–"
                lines.append(f"| `{name}` | {s} | {case} | {c['runs']} | {c['uav_obstacle']:.2f} | {by} | "
                             f"{c['uav_uav']:.2f} | {c['arrived']}/{c['uavs']} |")
    lines += ["", "The stage-2 training scene with its UAVs turned about the centre (obstacles fixed), "
              "trainer world_lag / ring, 4 mean-action episodes of 12 UAVs, collisions terminal as in "
              "training: share of UAVs arrived / collided.", "",
              "| actor | " + " | ".join(f"turned {d:g} deg" for d in args.turns) + " |",
              "|---|" + "---|" * len(args.turns)]
    for name, r in res["turned"].items():
        lines.append(f"| `{name}` | " + " | ".join(f"{c['arrived']:.0%} / {c['collided']:.0%}"
                                                  for c in r.values()) + " |")
    (HERE / f"{stem}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
