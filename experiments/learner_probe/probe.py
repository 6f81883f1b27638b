"""The learner probe: learner version 1 against each version-2 fix alone and all of them, from one start.

    python experiments/learner_probe/probe.py start             # CRL stage 1 under version 1's rules
    python experiments/learner_probe/probe.py arm v1            # one arm's stage 2 (see ARMS), then its
    python experiments/learner_probe/probe.py arm v2            #   evaluation; arms run in parallel
    python experiments/learner_probe/probe.py report            # results.json / results.md here

Runs live in runs/learner_probe/ (ignored). The start: CACDA-CRL's stage 1 (partial network, Table 3's
crossing, world_lag motion and ring visibility as the shipped runs, seed 0) for START_SAMPLES under
version 1's rules, expanded to the full network at stage 2's first iteration (Table 2's beta0, fresh
Adam moments) and checkpointed. Each arm resumes that checkpoint under its own rules and trains
ARM_SAMPLES of stage 2 (the paper's fixed obstacle field, scene stage2). Measured per arm, on the
arm's last actor: the stage's own field flown with the mean action, EVAL_ENVS episodes of its 12 UAVs
(seeds 1000+), arrivals, collisions and the score arrivals - collisions per UAV episode with its
standard error; the actor's pre-activations on one fixed set of stage-2 observations (random flights,
the same for every arm): the share beyond |3| and the median, per head; and from training, the
largest minibatch KL / KL_target, the largest beta and the mean idle share of UAV slots.
The decision rule is in README.md, written before any arm ran.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import shutil
import statistics
from pathlib import Path

import numpy as np
import torch

from cacda_bench.policies.network import ActorCritic
from cacda_bench.train.ppo import Learner
from cacda_bench.train.settings import StageSettings
from cacda_bench.train.sim2d import ACTIVE, Sim2D, Sim2DConfig
from cacda_bench.train.trainer import CHECKPOINT, METRICS, TrainConfig, Trainer, evaluate_policy

HERE = Path(__file__).resolve().parent
RUNS = HERE.parents[1] / "runs" / "learner_probe"
RESULTS = HERE  # where report writes
START_SAMPLES = 1_000_000  # CRL stage 1
ARM_SAMPLES = 120_000  # stage 2, per arm (15 of Table 2's iterations)
EVAL_ENVS = 8
V1 = Learner(likelihood="gaussian", kl_check="epoch", fields="parked")
ARMS = {
    "v1": V1,
    "likelihood": dataclasses.replace(V1, likelihood="censored"),
    "kl": dataclasses.replace(V1, kl_check="minibatch"),
    "dense": dataclasses.replace(V1, fields="dense"),
    "v2": Learner(),
}


def config(learner: Learner) -> TrainConfig:
    return TrainConfig(method="cacda-crl", budget=2 * START_SAMPLES, seed=0, threads=1,
                       stage=StageSettings(motion="world_lag", visibility="ring"), eval_every=0,
                       checkpoint_every_s=600.0, learner=learner)


def start() -> None:
    out = RUNS / "start"
    tr = Trainer(config(V1), out)
    if (out / CHECKPOINT).exists():
        tr.load(out / CHECKPOINT)
    while tr.stage_idx == 0 and tr.stage_samples < tr.stages[0].budget:
        tr.run(max_iterations=1)  # (a longer call would switch to stage 2 and go on there)
    if tr.stage_idx == 0:
        tr._next_stage()  # the expanded network, Table 2's beta0, fresh moments
        tr.save()
    print(f"start: stage {tr.stages[tr.stage_idx].name} at {tr.samples} samples", flush=True)


def arm(name: str) -> None:
    src, out = RUNS / "start", RUNS / name
    if not (out / CHECKPOINT).exists():
        shutil.rmtree(out, ignore_errors=True)
        shutil.copytree(src, out)
        (out / METRICS).unlink(missing_ok=True)
    tr = Trainer(config(ARMS[name]), out)
    tr.load(out / CHECKPOINT, keep_learner=True)
    first = START_SAMPLES
    while tr.samples - first < ARM_SAMPLES:
        tr.run(max_iterations=1)
    res = evaluate(tr.model)
    rows = [json.loads(r) for r in (out / METRICS).read_text().splitlines() if r]
    res["training"] = {
        "samples": tr.samples - first, "iterations": len(rows),
        "kl_max_ratio": max(r.get("kl_max_ratio", r["kl"] / tr.cfg.ppo.kl_target) for r in rows),
        "beta_max": max(r["beta"] for r in rows),
        "idle_fraction_mean": statistics.fmean(r["idle_fraction"] for r in rows),
        "epochs_pi_median": statistics.median(r["epochs_pi"] for r in rows),
        "success_rate_last5": statistics.fmean(r["success_rate"] for r in rows[-5:]),
        "collision_rate_last5": statistics.fmean(r["collision_rate"] for r in rows[-5:]),
    }
    res["learner"] = dataclasses.asdict(ARMS[name])
    (out / "probe.json").write_text(json.dumps(res, indent=2) + "\n")
    print(name, json.dumps(res), flush=True)


def fixed_observations(n_steps: int = 200, every: int = 10) -> tuple[torch.Tensor, torch.Tensor]:
    """Stage-2 observations of random flights (seeded; the same for every arm)."""
    sim = Sim2D(Sim2DConfig(scene="stage2", n_envs=4, motion="world_lag", visibility="ring", seed=99))
    rng = np.random.default_rng(99)
    lid, low = [], []
    for t in range(n_steps):
        act = np.stack([rng.uniform(0.0, 1.0, (sim.E, sim.N)), rng.uniform(-1.0, 1.0, (sim.E, sim.N))], -1)
        sim.step(act)
        if t % every == 0:
            o, fly = sim.observation(), sim.status == ACTIVE
            lid.append(o["lidar"][fly])
            low.append(np.concatenate([o["goal"][fly], o["neighbor"][fly], o["velocity"][fly]], axis=1))
    return torch.from_numpy(np.concatenate(lid)), torch.from_numpy(np.concatenate(low))


@torch.no_grad()
def evaluate(model: ActorCritic) -> dict[str, object]:
    model.eval()
    ep = [evaluate_policy(model, "stage2", lidar=True, comm=True, n_envs=1, deterministic=True,
                          seed=1000 + k, motion="world_lag", visibility="ring") for k in range(EVAL_ENVS)]
    n_uav = 12 * EVAL_ENVS
    arrived = sum(e["success_rate"] * 12 for e in ep)
    collided = sum(e["collision_rate"] * 12 for e in ep)
    outcomes = np.array([1.0] * round(arrived) + [-1.0] * round(collided) + [0.0] * (n_uav - round(arrived)
                                                                                    - round(collided)))
    lid, low = fixed_observations()
    z = model.actor(lid, low)
    sat = {head: {"beyond_3": float((z[:, k].abs() > 3.0).float().mean()), "median": float(z[:, k].median())}
           for k, head in enumerate(("speed", "turn"))}
    return {"uav_episodes": n_uav, "arrived": round(arrived), "collided": round(collided),
            "score": float(outcomes.mean()), "score_se": float(outcomes.std(ddof=1) / math.sqrt(n_uav)),
            "pre_activation": sat, "observations": len(low)}


def report() -> None:
    res = {name: json.loads((RUNS / name / "probe.json").read_text())
           for name in ARMS if (RUNS / name / "probe.json").exists()}
    (RESULTS / "results.json").write_text(json.dumps(res, indent=2) + "\n")
    base = res.get("v1")
    lines = ["# Learner probe: results", "",
             f"Command: see README.md. Start: CRL stage 1, {START_SAMPLES:,} samples under version 1's "
             "rules; "
             f"each arm {ARM_SAMPLES:,} stage-2 samples from it; mean action on stage 2's own field, "
             f"{EVAL_ENVS} x 12 UAV episodes (seeds 1000-{999 + EVAL_ENVS}).", "",
             "| arm | likelihood | KL check | fields | arrived | collided | score ± SE | vs v1 (SE of diff) "
             "| speed pre-act. beyond ±3 / median | turn beyond ±3 | max KL/KL_t | max beta | idle slots |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, r in res.items():
        ln, tr, pa = r["learner"], r["training"], r["pre_activation"]
        diff = "-"
        if base is not None and name != "v1":
            se = math.hypot(r["score_se"], base["score_se"])
            diff = f"{r['score'] - base['score']:+.3f} ({se:.3f})"
        lines.append(f"| {name} | {ln['likelihood']} | {ln['kl_check']} | {ln['fields']} | {r['arrived']} | "
                     f"{r['collided']} | {r['score']:+.3f} ± {r['score_se']:.3f} | {diff} | "
                     f"{pa['speed']['beyond_3']:.2f} / {pa['speed']['median']:+.1f} | "
                     f"{pa['turn']['beyond_3']:.2f} | {tr['kl_max_ratio']:.1f} | {tr['beta_max']:.2f} | "
                     f"{tr['idle_fraction_mean']:.2f} |")
    (RESULTS / "results.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=("start", "arm", "report"))
    ap.add_argument("name", nargs="?", choices=tuple(ARMS))
    ap.add_argument("--smoke", action="store_true", help="tiny sizes in runs/learner_probe_smoke (a check)")
    args = ap.parse_args()
    if args.smoke:
        global RUNS, RESULTS, START_SAMPLES, ARM_SAMPLES, EVAL_ENVS
        RUNS, START_SAMPLES, ARM_SAMPLES, EVAL_ENVS = RUNS.with_name("learner_probe_smoke"), 16000, 8000, 1
        RESULTS = RUNS
    torch.set_num_threads(1)
    if args.what == "start":
        start()
    elif args.what == "arm":
        if args.name is None:
            ap.error("arm: name one of " + ", ".join(ARMS))
        arm(args.name)
    else:
        report()


if __name__ == "__main__":
    main()
