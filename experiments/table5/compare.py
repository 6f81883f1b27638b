"""Side-by-side Table 5: the bench's results (experiments/table5/scene*/results.json, written by
`bash experiments/table5/run.sh`) beside the paper's Table 5, and the issue's targets checked.

    python experiments/table5/compare.py          -> experiments/table5/table5.md, targets.json
    python experiments/table5/compare.py --previous experiments/table5/v1 "version 1"
        ... with the learned rows of an earlier set of actors (that folder's scene*/results.json, e.g. the
        previous shipped actors' folders moved there before the new ones are flown) beside each scene's
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from cacda_bench.eval.report import read_results

HERE = Path(__file__).resolve().parent
METHODS = ("nh-orca", "ppo-nc", "cacda-drl", "cacda-crl")
NAMES = {"nh-orca": "NH-ORCA", "ppo-nc": "PPO-NC", "cacda-drl": "CACDA-DRL", "cacda-crl": "CACDA-CRL"}
# The paper's Table 5: (mean, std) of ANC, Time (s), Jerk (m/s^3); NH-ORCA was not run in scene 3.
PAPER: dict[str, dict[str, Any]] = {
    "scene1": {"nh-orca": ((0.00, 0), (16.98, 0.55), (5.58, 1.44)),
               "ppo-nc": ((0.40, 0.8), (14.21, 0.52), (3.02, 0.93)),
               "cacda-drl": ((0.00, 0), (15.58, 0.54), (3.76, 0.59)),
               "cacda-crl": ((0.00, 0), (15.02, 0.21), (3.11, 0.52))},
    "scene2": {"nh-orca": ((0.15, 0.48), (22.18, 0.66), (8.59, 1.96)),
               "ppo-nc": ((1.30, 1.31), (19.45, 0.32), (2.37, 0.59)),
               "cacda-drl": ((0.45, 0.80), (21.73, 1.19), (2.68, 0.61)),
               "cacda-crl": ((0.00, 0.00), (21.22, 1.19), (2.09, 0.77))},
    "scene3": {"nh-orca": None,
               "ppo-nc": ((4.45, 1.36), (39.88, 0.99), (1.81, 0.32)),
               "cacda-drl": ((0.85, 0.48), (40.52, 1.23), (1.42, 0.28)),
               "cacda-crl": ((0.00, 0.00), (41.94, 0.69), (1.67, 0.40))},
}


def cell(mean: float, std: float) -> str:
    return "–" if not math.isfinite(mean) else f"{mean:.2f} ({std:.2f})"


def _yn(t: dict, k: str) -> str:
    return "–" if k not in t else ("met" if t[k] else "NOT met")


def judge(scene: str, crl: tuple[float, float, float] | None, learned: dict[str, float]) -> dict[str, Any]:
    """Issue 6's targets in one scene from CRL's (ANC, arrival rate, arrival time), where flown, and the
    learned methods' ANC (PPO-NC's judged only when all three flew)."""
    t: dict[str, Any] = {}
    if crl is not None:
        anc, arrived, time = crl
        ref = PAPER[scene]["cacda-crl"][1][0]
        t.update(crl_zero_anc=anc == 0.0, crl_all_arrive=arrived == 1.0, crl_time_vs_paper=(time - ref) / ref,
                 crl_time_within_15pct=abs(time - ref) <= 0.15 * ref)
    if len(learned) == 3:
        t["ppo_nc_most_collisions"] = learned["ppo-nc"] >= max(learned.values())
    return t


def targets_table(targets: dict[str, dict[str, Any]]) -> list[str]:
    """The markdown table of `judge`'s verdicts, a row per scene."""
    lines = ["| scene | CRL ANC = 0 | CRL: every UAV arrives | CRL time vs paper (within 15 %) "
             "| PPO-NC collides most |", "|---|---|---|---|---|"]
    for scene, t in targets.items():
        tv = t.get("crl_time_vs_paper")
        tcell = "–" if tv is None or not math.isfinite(float(tv)) else \
            f"{100 * float(tv):+.1f} % ({_yn(t, 'crl_time_within_15pct')})"
        lines.append(f"| {scene} | {_yn(t, 'crl_zero_anc')} | {_yn(t, 'crl_all_arrive')} | {tcell} | "
                     f"{_yn(t, 'ppo_nc_most_collisions')} |")
    return lines


def judge_orca(scene: str, methods: dict[str, Any]) -> dict[str, Any]:
    """Issue 42's targets for NH-ORCA in scenes 1-2: time within 15 % of the paper's, ANC 0 in scene 1,
    ANC <= 0.3 with no static-obstacle contact in scene 2, and its Jerk above every learned method's."""
    r, paper = methods.get("nh-orca"), PAPER[scene].get("nh-orca")
    if r is None or paper is None:
        return {}
    ref = paper[1][0]
    t: dict[str, Any] = {"orca_time_vs_paper": (r["time"]["mean"] - ref) / ref}
    t["orca_time_within_15pct"] = abs(t["orca_time_vs_paper"]) <= 0.15
    if scene == "scene1":
        t["orca_anc_ok"] = r["anc"]["mean"] == 0.0
    else:
        static = sum(x.get("uav_static_obstacle", 0) for x in r["trials"])
        t["orca_anc_ok"] = r["anc"]["mean"] <= 0.3 and static == 0
    learned = [methods[m]["jerk"]["mean"] for m in ("ppo-nc", "cacda-drl", "cacda-crl") if m in methods]
    if len(learned) == 3:
        t["orca_jerk_highest"] = r["jerk"]["mean"] > max(learned)
    return t


def orca_table(targets: dict[str, dict[str, Any]]) -> list[str]:
    lines = ["| scene | time vs paper (within 15 %) | ANC (scene 1: 0; scene 2: <= 0.3, no static contact) "
             "| Jerk above every learned method |", "|---|---|---|---|"]
    for scene, t in targets.items():
        if "orca_time_vs_paper" not in t:
            continue
        tv = f"{100 * float(t['orca_time_vs_paper']):+.1f} % ({_yn(t, 'orca_time_within_15pct')})"
        lines.append(f"| {scene} | {tv} | {_yn(t, 'orca_anc_ok')} | {_yn(t, 'orca_jerk_highest')} |")
    return lines


def _row(name: str, r: dict, pc: list[str]) -> str:
    """One method's bench cells (`r`: its results.json entry) beside the paper's (`pc`)."""
    n = max(1, len(r["trials"]))
    uu = sum(t["uav_uav"] for t in r["trials"]) / n
    uo = sum(t["uav_obstacle"] for t in r["trials"]) / n
    us = sum(t.get("uav_static_obstacle", math.nan) for t in r["trials"]) / n
    b = [cell(r[k]["mean"], r[k]["std"]) for k in ("anc", "time", "jerk", "jerk_3d", "jerk_xy")]
    return (f"| {name} | {b[0]} | {pc[0]} | {b[1]} | {pc[1]} | {b[2]} | {pc[2]} "
            f"| {100 * r['success_rate']:.0f} % | {uu:.2f} | {uo:.2f} ({us:.2f}) | {b[3]} | {b[4]} |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--previous", nargs=2, metavar=("DIR", "LABEL"),
                    help="a folder of scene*/results.json from earlier actors, and their label")
    args = ap.parse_args(argv)
    lines = ["# Table 5: the bench beside the paper", "",
             "Regenerate: `bash experiments/table5/run.sh` (runs eval, then this script). Bench cells are",
             "mean (std) over the trials; Time is the mean arrival time of the UAVs that arrived, so read it",
             "with the arrival rate beside it. Paper cells are its Table 5 (Gazebo + PX4 SITL).", ""]
    targets: dict[str, dict[str, Any]] = {}
    policies: dict[str, dict] = {}
    for scene, paper in PAPER.items():
        path = HERE / scene / "results.json"
        if not path.exists():
            lines += [f"## {scene}", "", f"not run: {path} is missing", ""]
            continue
        res = read_results(path)
        policies.update(res.get("policies") or {})
        lines += [f"## {scene} ({res['trials']} trials per method, seed {res['seed']})", "",
                  "| Method | ANC bench | ANC paper | Time bench (s) | Time paper | Jerk bench | Jerk paper "
                  "| arrived | UAV–UAV | UAV–obstacle (static) | 3-D jerk, 10 Hz | horizontal jerk, 10 Hz |",
                  "|---|---|---|---|---|---|---|---|---|---|---|---|"]
        for m in METHODS:
            r = res["methods"].get(m)
            p = paper[m]
            pc = [cell(*v) for v in p] if p else ["not run"] * 3
            if r is None:
                lines.append(f"| {NAMES[m]} | – | {pc[0]} | – | {pc[1]} | – | {pc[2]} | – | – | – | – | – |")
                continue
            lines.append(_row(NAMES[m], r, pc))
        if args.previous:
            prev_path = Path(args.previous[0]) / scene / "results.json"
            if not prev_path.exists():
                raise SystemExit(f"--previous {args.previous[0]}: no {prev_path}")
            prev = read_results(prev_path)
            for m in METHODS[1:]:  # the learned methods
                if m in prev["methods"]:
                    pc = [cell(*v) for v in paper[m]]
                    lines.append(_row(f"{NAMES[m]} ({args.previous[1]})", prev["methods"][m], pc))
        lines.append("")
        crl = res["methods"].get("cacda-crl")
        learned = {m: res["methods"][m]["anc"]["mean"] for m in ("ppo-nc", "cacda-drl", "cacda-crl")
                   if m in res["methods"]}
        targets[scene] = judge(scene, None if crl is None else
                               (crl["anc"]["mean"], crl["success_rate"], crl["time"]["mean"]), learned)
        targets[scene].update(judge_orca(scene, res["methods"]))
    lines += ["## Targets (issue 6)", "", *targets_table(targets)]
    lines += ["", "## NH-ORCA's targets (issue 42)", "", *orca_table(targets)]
    lines += ["", "## Policies flown", ""]
    for m, info in policies.items():
        sel = info.get("selected") or {}
        lines.append(f"- {NAMES.get(m, m)}: `{Path(info['path']).name}` sha256 {info['sha256'][:12]}, "
                     f"{info['samples']:,} training samples, selected iteration {sel.get('iteration')}, "
                     f"training {'finished' if info.get('finished') else 'unfinished'}")
    (HERE / "table5.md").write_text("\n".join(lines) + "\n")
    (HERE / "targets.json").write_text(json.dumps(targets, indent=2) + "\n")
    print((HERE / "table5.md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
