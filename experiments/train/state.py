"""The state of the shipped training runs, as the table in experiments/train/README.md gives it.

    python experiments/train/state.py   -> prints the Markdown table

Per run: samples reached of the budget, the last stage's samples, the in-loop selected iteration
(policy.pt) and, where `python -m cacda_bench.train.select` has run, the post-hoc choice
(selected.pt) with its rates on the training scenes (mean action / sampled: arrivals, collisions).
"""

from __future__ import annotations

import json
from pathlib import Path

from cacda_bench.policies.files import read_checkpoint

HERE = Path(__file__).resolve().parent
RUNS = ("cacda-crl", "cacda-drl", "ppo-nc")


def _rates(c: dict, scene: str) -> str:
    r = c[scene]
    det, smp = r["mean_action"], r["sampled"]
    out = f"{det['success_rate']:.0%} / {det['collision_rate']:.0%}"
    if smp:
        out += f", sampled {smp['success_rate']:.0%} / {smp['collision_rate']:.0%}"
    return out


def main() -> int:
    print("| run | samples (of budget) | last stage's samples | in-loop selected (samples) | "
          "post-hoc selected (samples) of candidates | stage 1 scene: arrived / collided | "
          "stage 2 scene: arrived / collided |")
    print("|---|---|---|---|---|---|---|")
    for run in RUNS:
        d = HERE / run
        if not (d / "policy.pt").is_file():
            continue
        pol = read_checkpoint(d / "policy.pt")
        budget = json.loads((d / "config.json").read_text())["budget"]
        sel = pol["selected"]
        row = [f"`{run}`", f"{pol['samples'] / 1e6:.2f} M ({budget / 1e6:.0f} M)",
               f"{pol['stage_samples'] / 1e6:.2f} M of {pol['stage_budget'] / 1e6:.2f} M ({pol['stage']})",
               f"{sel['iteration']} ({sel['samples'] / 1e6:.2f} M)"]
        if (d / "selection.json").is_file() and (d / "selected.pt").is_file():
            s = json.loads((d / "selection.json").read_text())
            c = next(c for c in s["candidates"] if c["file"] == s["selected"])
            row += [f"{c['iteration']} ({c['samples'] / 1e6:.2f} M) of {len(s['candidates'])}",
                    *(_rates(c, sc) if sc in c else "-" for sc in ("stage1", "stage2"))]
        else:
            row += ["-", "-", "-"]
        print("| " + " | ".join(row) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
