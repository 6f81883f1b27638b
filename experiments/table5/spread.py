"""Table 5's learned rows flown with other actors that the selection cannot tell apart from the shipped one.

`train.select` ranks a run's candidates by their score on the training scenes; 2026-12-21 measured that
score to vary by ~0.05-0.1 between repeats of a candidate's episodes and found the leading candidates of
each run within that noise of each other (experiments/train/selection_noise_*.md). This flies each given
actor on the bench as Table 5 does (`python -m cacda_bench.eval SCENE --trials N --methods METHOD --policy
METHOD=FILE`, scenes 1-3), so that the spread of a method's row across such actors can be set beside the
differences between methods, and each method reported as the mean over its actors (with the standard
error across them), the issue's targets judged on those means. The actors are copied into `OUT/actors/`
first (linked where a file is already a committed copy: another table's, or experiments/train/averaged/),
and the command written into the table flies those copies, so that it is regenerated from committed files
(snapshots are not committed).

    python experiments/table5/spread.py --actors cacda-crl=FILE ... [--trials 20] [--out DIR]
    python experiments/table5/spread.py --actors experiments/table5/spread/actors/*.pt   (METHOD-iterN.pt)
    -> DIR/spread.json, DIR/spread.md and every flight's eval folder DIR/METHOD-iterN/sceneK/
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

from cacda_bench.errors import UserInputError
from cacda_bench.eval.report import read_results
from cacda_bench.policies.files import read_checkpoint
from cacda_bench.train.select import mean_se

HERE = Path(__file__).resolve().parent
AVERAGED = HERE.parent / "train" / "averaged"
sys.path.insert(0, str(HERE))
from compare import judge, targets_table  # noqa: E402

SCENES = ("scene1", "scene2", "scene3")
LEARNED = ("cacda-crl", "cacda-drl", "ppo-nc")


def parse_actor(text: str) -> tuple[str, Path]:
    """METHOD=FILE, or a copy already named METHOD-iterN.pt."""
    if "=" in text:
        method, _, file = text.partition("=")
    else:
        stem = Path(text).stem
        method, file = stem.rpartition("-avg" if "-avg" in stem else "-iter")[0], text
    if method not in LEARNED:
        raise UserInputError(f"--actors {text}: expected METHOD=FILE with METHOD one of {', '.join(LEARNED)}")
    if not Path(file).is_file():
        raise UserInputError(f"--actors {text}: no such policy file")
    return method, Path(file)


def actor_name(ck: dict[str, Any]) -> str:
    """An actor's name in the tables: its iteration, or `avg A-B` for experiments/train/average.py's mean of
    snapshots A..B."""
    its = (ck.get("averaged") or {}).get("iterations")
    return f"avg {its[0]}-{its[-1]}" if its else str(ck["selected"]["iteration"])


def _actor(row: dict[str, Any]) -> str:
    return str(row.get("actor", row["iteration"]))  # rows written before 2026-12-21 name iterations only


def keep(file: Path, copy: Path) -> None:
    """Put the actor at `copy`: a relative link where `file` is already a committed copy that nothing
    rewrites (another table's, `experiments/table5/*/actors/`, or an averaged actor of
    `experiments/train/averaged/`: the same actor in two places is stored once), a copy otherwise."""
    if copy.is_symlink() or copy.exists():
        copy.unlink()
    real = file.resolve()
    if (real.parent.name == "actors" and real.parent.parent.parent == HERE) or real.parent == AVERAGED:
        copy.symlink_to(os.path.relpath(real, copy.parent))
    else:
        shutil.copyfile(file, copy)


def summary(results: dict[str, Any], method: str) -> dict[str, float]:
    m = results["methods"][method]
    arrived = [t for trial in m["trials"] for t in trial["arrival_times"]]
    return {"anc": m["anc"]["mean"], "anc_std": m["anc"]["std"], "success_rate": m["success_rate"],
            "time": m["time"]["mean"], "uav_uav": sum(t["uav_uav"] for t in m["trials"]) / len(m["trials"]),
            "uav_obstacle": sum(t["uav_obstacle"] for t in m["trials"]) / len(m["trials"]),
            "arrived_uavs": sum(1 for t in arrived if math.isfinite(t)), "uavs": len(arrived)}


def means(rows: list[dict[str, Any]]) -> tuple[dict[str, dict[str, Any]], dict[str, dict[str, Any]]]:
    """Each method's row as the mean over its actors (each actor one draw of what the method's training
    and selection deliver), with the standard error across actors (None for a single actor), and the
    issue's targets judged on those means: CRL's ANC 0 and every UAV arriving (so for each of its actors),
    its time within 15 % of Table 5's, PPO-NC's mean ANC the highest of the learned methods."""
    out: dict[str, dict[str, Any]] = {}
    for method in dict.fromkeys(r["method"] for r in rows):
        mine = [r for r in rows if r["method"] == method]
        out[method] = {"actors": [_actor(r) for r in mine], "scenes": {}}
        for s in SCENES:
            cell: dict[str, Any] = {}
            for key in ("anc", "success_rate", "time"):
                xs = [float(r["scenes"][s][key]) for r in mine]
                m, se = mean_se(xs) if len(xs) > 1 else (xs[0], None)
                cell[key], cell[f"{key}_se"] = m, se
            out[method]["scenes"][s] = cell
    targets = {s: judge(s, tuple(out["cacda-crl"]["scenes"][s][k] for k in ("anc", "success_rate", "time"))
                        if "cacda-crl" in out else None,
                        {m: out[m]["scenes"][s]["anc"] for m in LEARNED if m in out}) for s in SCENES}
    return out, targets


def _pm(m: float, se: float | None, fmt: str, scale: float = 1.0) -> str:
    return format(scale * m, fmt) + ("" if se is None else " ± " + format(scale * se, fmt))


def report(rows: list[dict[str, Any]], trials: int, out: Path) -> str:
    """The table; its command flies the committed copies (the same actors, whatever files were given)."""
    copies = " ".join(r["file"] for r in rows)
    extra = "" if out.resolve() == (HERE / "spread").resolve() else f" --out {os.path.relpath(out)}"
    lines = ["# Table 5's learned rows, each method flown with several of its actors", "",
             f"`python experiments/table5/spread.py --actors {copies} --trials {trials}{extra}`", "",
             f"Each actor flown as Table 5 flies it: scenes 1-3, {trials} trials, seeds 0-{trials - 1}. "
             "ANC: collisions per trial (UAV-UAV + UAV-obstacle); arrived: the share of UAVs that reach "
             "their goals; time: the mean arrival time of those that arrive.", "",
             "| method | actor (iteration, samples) | "
             + " | ".join(f"{s} ANC / arrived / time" for s in SCENES) + " |",
             "|---|---|" + "---|" * len(SCENES)]
    for r in rows:
        cells = [f"{c['anc']:.2f} / {100 * c['success_rate']:.0f} % / {c['time']:.1f} s"
                 for c in (r["scenes"][s] for s in SCENES)]
        lines.append(f"| {r['method']} | {_actor(r)} ({r['samples']:,}) | " + " | ".join(cells) + " |")
    lines += ["", "Range across each method's actors (min–max):", "",
              "| method | " + " | ".join(f"{s} ANC | {s} arrived" for s in SCENES) + " |",
              "|---|" + "---|---|" * len(SCENES)]
    for method in dict.fromkeys(r["method"] for r in rows):
        mine = [r for r in rows if r["method"] == method]
        cells = []
        for s in SCENES:
            anc = [r["scenes"][s]["anc"] for r in mine]
            arr = [100 * r["scenes"][s]["success_rate"] for r in mine]
            cells += [f"{min(anc):.2f}–{max(anc):.2f}", f"{min(arr):.0f}–{max(arr):.0f} %"]
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
    avg, targets = means(rows)
    lines += ["", "Each method as the mean over its actors (± the standard error across actors):", "",
              "| method | actors | " + " | ".join(f"{s} ANC / arrived / time" for s in SCENES) + " |",
              "|---|---|" + "---|" * len(SCENES)]
    for method, a in avg.items():
        cells = [f"{_pm(c['anc'], c['anc_se'], '.2f')} / "
                 f"{_pm(c['success_rate'], c['success_rate_se'], '.1f', 100)} % / "
                 f"{_pm(c['time'], c['time_se'], '.1f')} s" for c in (a["scenes"][s] for s in SCENES)]
        lines.append(f"| {method} | {', '.join(map(str, a['actors']))} | " + " | ".join(cells) + " |")
    if any(targets.values()):
        lines += ["", "The issue's targets judged on those means:", "", *targets_table(targets)]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ap = argparse.ArgumentParser(prog="python experiments/table5/spread.py", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--actors", nargs="+", required=True, metavar="METHOD=FILE")
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--out", type=Path, default=HERE / "spread")
    args = ap.parse_args(argv)
    try:
        if args.trials < 1:
            raise UserInputError(f"--trials {args.trials}: expected at least 1")
        actors = []
        for text in args.actors:
            method, file = parse_actor(text)
            ck = read_checkpoint(file)
            if ck.get("method") != method:
                raise UserInputError(f"--actors {text}: the file holds a {ck.get('method')} policy")
            sel = ck["selected"]
            actors.append((method, file, actor_name(ck), int(sel["iteration"]), int(sel["samples"])))
    except UserInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    (args.out / "actors").mkdir(parents=True, exist_ok=True)
    rows = []
    for method, file, actor, iteration, samples in actors:
        name = f"{method}-{actor.replace(' ', '')}" if actor.startswith("avg") else \
            f"{method}-iter{iteration}"
        copy = args.out / "actors" / f"{name}.pt"
        if file.resolve() != copy.resolve():
            keep(file, copy)
        row: dict[str, Any] = {"method": method, "actor": actor, "iteration": iteration, "samples": samples,
                               "file": os.path.relpath(copy), "given": str(file), "scenes": {}}
        for scene in SCENES:
            out = args.out / name / scene
            cmd = [sys.executable, "-m", "cacda_bench.eval", scene, "--trials", str(args.trials), "--methods",
                   method, "--policy", f"{method}={row['file']}", "--quiet", "--force", "--out",
                   os.path.relpath(out)]
            if subprocess.run(cmd, check=False).returncode != 0:
                print(f"error: {' '.join(cmd)} failed", file=sys.stderr)
                return 1
            row["scenes"][scene] = summary(read_results(out / "results.json"), method)
        rows.append(row)
        print(f"{name}: " + ", ".join(f"{s} {row['scenes'][s]['anc']:.2f} ANC "
                                      f"{100 * row['scenes'][s]['success_rate']:.0f} %" for s in SCENES))
    (args.out / "spread.json").write_text(json.dumps({"argv": argv, "trials": args.trials, "rows": rows},
                                                     indent=1) + "\n")
    (args.out / "spread.md").write_text(report(rows, args.trials, args.out))
    print((args.out / "spread.md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
