"""Does the trainer's open crossing, flown small, tell which CRL actors keep scene 1?

Each CRL run's in-loop selected actor (policy.pt) flies stage 1's 12-UAV crossing in the 2-D trainer
(world_lag / ring, as the runs' last stages) with its starts and goals scaled by K about the centre
(Table 3's 18 m circle at K = 1; CRL's `--stage1-scale 0.33 1` trains K in that range): one
mean-action episode and SAMPLED sampled-action episodes per K, beside the bench's scene 1 (6 UAVs,
experiments/curriculum/RUN/scene1/results.json, 20 trials) and the trainer's own scene-1 episode.
Scene 1 is flown here only to measure this relation; `train.select --crossing-scales` flies
training scenes only.

    python experiments/curriculum/crossing_scales.py   (-> crossing_scales.md / .json, ~5 min on a core)
"""

from __future__ import annotations

import json
from pathlib import Path

from cacda_bench.policies.learned import load_policy
from cacda_bench.train.trainer import evaluate_policy

HERE = Path(__file__).resolve().parent
TRAIN = HERE.parent / "train"
RUNS = ("cacda-crl-scale", "cacda-crl-rehearse", "cacda-crl-scale-rotate", "cacda-crl-rehearse-rotate",
        "cacda-crl-scale-shift", "cacda-crl-rehearse-shift", "cacda-crl-scale-randobst",
        "cacda-crl-rehearse-moving", "cacda-crl-rehearse-sparse")
SCALES = (0.33, 0.4, 0.5, 0.55, 0.75, 1.0)
SAMPLED = 4
MODELS = {"motion": "world_lag", "visibility": "ring"}


def main() -> None:
    rows = []
    for run in RUNS:
        _, model = load_policy(TRAIN / run / "policy.pt")
        row: dict = {"run": run}
        for k in SCALES:
            det = evaluate_policy(model, "stage1", lidar=True, comm=True, n_envs=1, scale=(k, k), **MODELS)
            smp = evaluate_policy(model, "stage1", lidar=True, comm=True, n_envs=SAMPLED, deterministic=False,
                                  seed=1, scale=(k, k), **MODELS)
            row[f"{k:g}"] = {"mean_action": det, "sampled": smp}
        row["trainer_scene1"] = evaluate_policy(model, "scene1", lidar=True, comm=True, n_envs=1, **MODELS)
        bench = HERE / run / "scene1" / "results.json"
        if bench.is_file():
            m = json.loads(bench.read_text())["methods"]["cacda-crl"]
            row["bench_scene1_anc"] = m["anc"]["mean"]
        rows.append(row)
    (HERE / "crossing_scales.json").write_text(json.dumps(
        {"scales": SCALES, "sampled_envs": SAMPLED, "models": MODELS, "rows": rows}, indent=1) + "\n")
    head = " | ".join(f"K = {k:g}" for k in SCALES)
    lines = ["# Stage 1's crossing flown small in the trainer, beside scene 1 on the bench", "",
             "`python experiments/curriculum/crossing_scales.py`: each cell is the mean-action episode's "
             "arrived / collided share of the 12 UAVs, then the sampled episodes' arrived share "
             f"({SAMPLED} episodes); world_lag / ring. Bench scene 1: ANC over 20 trials "
             "(experiments/curriculum/compare.md); trainer scene 1: one mean-action episode, "
             "arrived / collided.",
             "", f"| run | {head} | trainer scene 1 | bench scene 1 ANC |",
             "|---|" + "---|" * (len(SCALES) + 2)]
    for r in rows:
        cells = []
        for k in SCALES:
            c = r[f"{k:g}"]
            det, smp = c["mean_action"], c["sampled"]
            cells.append(f"{det['success_rate']:.0%} / {det['collision_rate']:.0%}, "
                         f"{smp['success_rate']:.0%}")
        t = r["trainer_scene1"]
        anc = f"{r['bench_scene1_anc']:.2f}" if "bench_scene1_anc" in r else "–"
        lines.append(f"| `{r['run']}` | " + " | ".join(cells)
                     + f" | {t['success_rate']:.0%} / {t['collision_rate']:.0%} | {anc} |")
    (HERE / "crossing_scales.md").write_text("\n".join(lines).replace("%", " %") + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
