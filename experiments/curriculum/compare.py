"""CRL's stage 2 with and without rehearsal of stage 1's crossing and a turned (and shifted) layout, on
the bench, beside Table 5 (every run of RUNS that has results).

    python experiments/curriculum/compare.py   -> experiments/curriculum/compare.md
(after `bash experiments/curriculum/run.sh`, which writes RUN/SCENE/results.json)
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "table5"))
from compare import PAPER  # noqa: E402

RUNS = {"cacda-crl-scale": "stage 1 scaled, stage 2 as the paper",
        "cacda-crl-rehearse": "stage 1 scaled, stage 2 rehearsing it (2 of 8 envs)",
        "cacda-crl-scale-rotate": "`cacda-crl-scale` at 2.08 M samples, then stage 2 in turned layouts",
        "cacda-crl-rehearse-rotate": "`cacda-crl-rehearse` at 1.86 M samples, then stage 2 in turned layouts "
                                     "(still rehearsing)",
        "cacda-crl-scale-shift": "`cacda-crl-scale-rotate` at 2.38 M samples, then stage 2 turned and "
                                 "shifted within 5 m",
        "cacda-crl-rehearse-shift": "`cacda-crl-rehearse-rotate` at 2.08 M samples, then stage 2 turned and "
                                    "shifted within 5 m (still rehearsing)",
        "cacda-crl-scale-randobst": "`cacda-crl-scale-shift` at 2.75 M samples, then stage 2 turned, shifted "
                                    "and in random obstacle fields (Table 5's CRL on 2026-12-17)",
        "cacda-crl-rehearse-moving": "`cacda-crl-scale-randobst` at 3.51 M samples, then also two random "
                                     "moving obstacles and 3 of 8 envs rehearsing the crossing at U(0.4, 1) "
                                     "(2026-12-17)",
        "cacda-crl-rehearse-sparse": "`cacda-crl-scale-randobst` at 3.51 M samples, then 3 of 8 envs "
                                     "rehearsing the crossing at U(0.33, 1) with 4-12 of its UAVs "
                                     "(2026-12-17; 2026-12-17's Table 5 flew its train.select choice, "
                                     "iteration 525, this is its in-loop one; 2026-12-17's Table 5 flies "
                                     "its continuation `cacda-crl-rehearse1-sparse`)"}
SCENES = ("scene1", "scene2", "scene3")


def _cell(m: dict, k: str) -> str:
    return f"{m[k]['mean']:.2f} ({m[k]['std']:.2f})" if m[k]["mean"] == m[k]["mean"] else "–"


def main() -> None:
    runs = {r: w for r, w in RUNS.items() if (HERE / r / "scene3" / "results.json").is_file()}
    lines = ["# CRL's stage 2, with and without stage-1 rehearsal, in turned or shifted layouts and random "
             "obstacle fields, on the bench", "",
             "`bash experiments/curriculum/run.sh` (eval of each run's policy.pt, mean action, §4.1's "
             "height noise; then `python experiments/curriculum/compare.py`)", ""]
    t5 = {s: json.loads((HERE.parent / "table5" / s / "results.json").read_text()) for s in SCENES}
    shipped = {s: t5[s]["methods"]["cacda-crl"] for s in SCENES}
    t5_path = str(t5["scene1"]["policies"]["cacda-crl"]["path"])
    # Table 5's CRL gets its own row unless one of the runs here flew the same actor (its run and
    # selected iteration: 2026-12-17's selected.pt was its policy.pt; 2026-12-17's is not)
    t5_iter = (t5["scene1"]["policies"]["cacda-crl"].get("selected") or {}).get("iteration")
    pols = {r: json.loads((HERE / r / "scene1" / "results.json").read_text())["policies"]["cacda-crl"]
            for r in runs}
    t5_run = next((r for r in runs if f"/{r}/" in t5_path
                   and (pols[r].get("selected") or {}).get("iteration") == t5_iter), None)
    for run, what in runs.items():
        pol = pols[run]
        sel = pol.get("selected") or {}
        lines.append(f"- `{run}` ({what}): `{pol['path']}`, selected iteration {sel.get('iteration')} "
                     f"({int(sel.get('samples') or 0):,} samples; run at {int(pol['samples']):,}, stage 2 "
                     f"{int(pol['stage_samples']):,} of {int(pol['stage_budget']):,})")
    lines += ([f"- Table 5's CRL (`experiments/table5/`) is `{t5_run}`"] if t5_run else
              [f"- shipped CRL (`experiments/table5/`, Table 5's run): `{t5_path}`"])
    lines += ["",
              "| scene | actor | trials | ANC (std) | UAV–UAV | UAV–obstacle | arrived | time (s) | jerk "
              "| paper CRL: ANC, time |", "|---|---|---|---|---|---|---|---|---|---|"]
    for s in SCENES:
        p = PAPER[s]["cacda-crl"]
        paper = f"{p[0][0]:.2f}, {p[1][0]:.2f}"
        rows = [(f"`{run}`", json.loads((HERE / run / s / "results.json").read_text())["methods"]
                 ["cacda-crl"]) for run in runs] + ([] if t5_run else [("shipped CRL", shipped[s])])
        for name, m in rows:
            n = len(m["trials"])
            uu = sum(t["uav_uav"] for t in m["trials"]) / n
            uo = sum(t["uav_obstacle"] for t in m["trials"]) / n
            lines.append(f"| {s} | {name} | {n} | {_cell(m, 'anc')} | {uu:.2f} | {uo:.2f} | "
                         f"{100 * m['success_rate']:.0f} % | {_cell(m, 'time')} | {_cell(m, 'jerk')} | "
                         f"{paper} |")
    (HERE / "compare.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
