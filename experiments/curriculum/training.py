"""Stage 2 of the 2026-12-16 CRL runs, their 2026-12-16 continuations in turned layouts, their
2026-12-17 continuations in turned and shifted layouts, and the 2026-12-17 continuations (CRL, DRL and
PPO-NC) with random obstacle fields, and the 2026-12-17 continuations of those (CRL also rehearsing
the crossing) with two random moving obstacles, and the 2026-12-17 ones (CRL rehearsing sparse
crossings, DRL and PPO-NC going on in the 2026-12-17 stage), the 2026-12-17 CRL (1 of 8 rehearsing)
and the 2026-12-17 -goal runs (all three with 3 random obstacles before the goals, `--goal-obstacles
3`), the 2026-12-17 -sigma runs (the same stage exploring with sigma 0.15 instead of 0.3, `--sigma
0.15`; their "sampled" column and selection score are sampled with 0.15, so they do not compare with
the earlier stages' 0.3, while the mean-action columns do) and `cacda-crl-goal6` (six goal obstacles,
in its evaluations too; stopped after 0.24 M samples), the 2026-12-18 -clear runs (the sigma stage with
the obstacle clearance shaping, `--clearance 2`; sampled with 0.15 too), the 2026-12-18 -prox runs (the
sigma stage with the obstacle proximity penalty, `--proximity 0.1 1.5`; sampled with 0.15 too), the
2026-12-21 -batch runs (the sigma stage collecting 32 000 samples per update, `--t-max 32000`, evaluated
every 2 of those iterations; sampled with 0.15 too), the 2026-12-21 -lam runs (the goal stage, sigma
0.3, with GAE lambda 0.5 instead of Table 2's 0.95, `--gae-lambda 0.5`; continued on 2026-12-21, whose
iterations also log the critic's explained variance), the 2026-12-21 -lrv runs (the lambda stage fitting
its critic with Adam's step 1e-4 instead of Table 2's 1e-3, `--critic-lr 1e-4 --carry-optimizer`), the
2026-12-21 -lrv3 runs (that stage with the critic's step 3e-4, `--critic-lr 3e-4 --carry-optimizer`), from
their metrics: every
model-selection evaluation of each run's own (last) stage (the -long runs' stage began in their
-randobst runs).

    python experiments/curriculum/training.py   -> experiments/curriculum/training.md

Evaluation (trainer, world_lag / ring, 12 UAVs; train/trainer.py `_select`): on the stage-2 scene
one mean-action and two sampled episodes per UAV, score = arrivals - collisions (sampled weighted 2);
a rehearsing run also scores the crossing at its rehearsal scale's ends and middle (k = 0.33, 0.665
and 1; the 2026-12-17 run 0.4, 0.7 and 1; mean action; the 2026-12-17 run 0.33, 0.665 and 1, each
with its own random 4 to 12 of the UAVs, the same draws every time) and its selection score is the
mean of the two. In a turned-layout stage (`stage2_rotate`) the mean action flies four
fixed turns of the stage-2 scene and the sampled episodes random ones; in a turned and shifted stage
(`stage2_rotate_shift5`) likewise, four fixed turns-and-shifts, and with random fields
(`..._randobst`) four fixed turns, shifts and fields, and with movers (`..._moving2`) or goal obstacles
(`..._goal3`) their draws too.
"""

from __future__ import annotations

import json
from pathlib import Path

HERE = Path(__file__).resolve().parent
TRAIN = HERE.parent / "train"
RUNS = ("cacda-crl-scale", "cacda-crl-rehearse", "cacda-crl-scale-rotate", "cacda-crl-rehearse-rotate",
        "cacda-crl-scale-shift", "cacda-crl-rehearse-shift", "cacda-crl-scale-randobst",
        "cacda-drl-shift", "ppo-nc-shift", "cacda-drl-randobst", "ppo-nc-randobst",
        "cacda-crl-rehearse-moving", "cacda-drl-moving", "ppo-nc-moving",
        "cacda-crl-rehearse-sparse", "cacda-drl-long", "ppo-nc-long", "cacda-crl-rehearse1-sparse",
        "cacda-crl-goal", "cacda-drl-goal", "ppo-nc-goal", "cacda-crl-goal6",
        "cacda-crl-sigma", "cacda-drl-sigma", "ppo-nc-sigma", "cacda-crl-clear", "cacda-drl-clear",
        "ppo-nc-clear", "cacda-crl-prox", "cacda-drl-prox", "ppo-nc-prox", "cacda-crl-batch",
        "cacda-drl-batch", "ppo-nc-batch", "cacda-crl-lam", "cacda-drl-lam", "ppo-nc-lam",
        "cacda-crl-lrv", "cacda-drl-lrv", "ppo-nc-lrv", "cacda-crl-lrv3", "cacda-drl-lrv3", "ppo-nc-lrv3")
SHIPPED = ("cacda-crl", "cacda-drl", "ppo-nc")  # the 2026-12-16 runs


def _median(x: list[float]) -> float:
    return sorted(x)[len(x) // 2]


def _spread(x: list[float]) -> str:
    q = sorted(x)
    return f"median {_median(x):.2f}, quartiles {q[len(q) // 4]:.2f} to {q[3 * len(q) // 4]:.2f}"


def main() -> None:
    lines = ["# Stage 2 of CRL with and without rehearsal, and of the moved-layout continuations: "
             "the in-loop evaluations", "",
             "`python experiments/curriculum/training.py` (from each run's metrics.jsonl)", ""]
    for run in RUNS:
        if not (TRAIN / run / "metrics.jsonl").is_file():
            continue
        rows = [json.loads(r) for r in (TRAIN / run / "metrics.jsonl").read_text().splitlines() if r]
        # a run copied from another holds the other's rows first: its own stage is its last
        s2 = [r for r in rows if r["stage"] == rows[-1]["stage"]]
        if not s2:
            continue
        last = rows[-1]
        lines += [f"## `{run}`: {last['samples_total']:,} samples "
                  f"({last['stage']}: {last['stage_samples']:,}), "
                  f"iteration {last['iteration']}", "",
                  "| iteration | samples | stage-2 scene mean action: arrived / collided | sampled | "
                  "crossing (mean action, 3 sizes): arrived / collided | selection score | "
                  "training episodes: arrived / collided |", "|---|---|---|---|---|---|---|"]
        for r in s2:
            if "eval_score" not in r:
                continue
            reh = (f"{r['eval_rehearsal_success']:.0%} / {r['eval_rehearsal_collision']:.0%}"
                   if "eval_rehearsal_success" in r else "–")
            lines.append(f"| {r['iteration']} | {r['samples_total']:,} | "
                         f"{r['eval_success_mean_action']:.0%} / {r['eval_collision_mean_action']:.0%} | "
                         f"{r['eval_success_sampled']:.0%} / "
                         f"{r['eval_collision_sampled']:.0%} | {reh} | {r['eval_score']:.2f} | "
                         f"{r['success_rate']:.0%} / {r['collision_rate']:.0%} |")
        upd = sorted(r["update_s"] for r in s2)
        early = sum(r["epochs_pi"] < 20 for r in s2)
        short = sum(r["epochs_pi"] <= 2 for r in s2)
        lines += ["", f"Median update {upd[len(upd) // 2]:.0f} s per iteration (runs sharing the two cores: "
                  "experiments/train/README.md). "
                  f"Actor updates stopped early by the KL limit (4 KL_target, Algorithm 1): {early} of "
                  f"{len(s2)} "
                  f"stage-2 iterations, {short} of them after 1-2 of the 20 epochs. "
                  f"The actor's KL per iteration: median {_median([r['kl'] for r in s2]):.4f} (KL_target "
                  f"0.0015), beta {min(r['beta'] for r in s2):.3g} to {max(r['beta'] for r in s2):.3g} "
                  "(Algorithm 1 adapts it to hold the KL near KL_target)."]
        ev = [r["v_explained_variance"] for r in s2 if "v_explained_variance" in r]
        if ev:  # logged from 2026-12-21 on
            lines[-1] += (f" The critic's explained variance of each batch's returns (before it fits "
                          f"them; {len(ev)} iterations): {_spread(ev)}")
            ev0 = [r["v_explained_variance"] for r in rows if r["stage"] != last["stage"]
                   and "v_explained_variance" in r]
            if ev0:
                lines[-1] += f"; in the stage before ({len(ev0)} iterations that logged it): {_spread(ev0)}"
            lines[-1] += "."
        lines.append("")
    lines += ["## For comparison: the 2026-12-16 runs' first 60 stage-2 iterations", "",
              "| run | actor updates stopped early by the KL limit | of them after 1-2 of the 20 epochs |",
              "|---|---|---|"]
    for run in SHIPPED:
        rows = [json.loads(r) for r in (TRAIN / run / "metrics.jsonl").read_text().splitlines() if r]
        s2 = [r for r in rows if r["stage"].startswith("stage2") and "epochs_pi" in r][:60]
        lines.append(f"| `{run}` | {sum(r['epochs_pi'] < 20 for r in s2)} of {len(s2)} | "
                     f"{sum(r['epochs_pi'] <= 2 for r in s2)} |")
    (HERE / "training.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
