"""How much of a selection's ranking is its episodes' luck: chosen candidates flown again, repeatedly.

`python -m cacda_bench.train.select` scores each candidate on one draw of its episodes (the stage-2
field's random layouts, the sampled actions' noise); two candidates a few hundredths apart may be apart
by that draw alone. This flies the given iterations of a run (its snapshots; the run's committed
`selected.pt` stands in for its last choice's snapshot, as keep_selected.py does) `--repeats` times each
with select's `--repeats` (in a scratch folder: the run is not touched), every candidate in the models and
layout of the run's last stage (`policy.pt`, as select flies them), and reports each candidate's mean score
with its standard error, and its difference from the best, paired by repeat (repeat k flies the same
layouts and draws the same noise for every candidate), with that difference's standard error. `--files`
flies other policy files beside them (e.g. experiments/train/average.py's averaged actors).

    python experiments/train/selection_noise.py experiments/train/cacda-crl-lrv --iterations 685 990 945 \\
        --repeats 4 --name crl-lrv -- --crossing-scales 0.5 0.75 1     (select's options after --)
    -> experiments/train/selection_noise_NAME.json and .md (or --out DIR)
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
import tempfile
from pathlib import Path
from typing import Any

from cacda_bench.errors import UserInputError
from cacda_bench.train import select

HERE = Path(__file__).resolve().parent


def snapshot(run: Path, iteration: int) -> Path:
    """The run's actor of `iteration`: its snapshot, or its committed selected.pt where that is the one."""
    snap = run / "snapshots" / f"iter{iteration:05d}.pt"
    if snap.is_file():
        return snap
    chosen = run / select.SELECTION
    if ((run / "selected.pt").is_file() and chosen.is_file()
            and json.loads(chosen.read_text()).get("selected_iteration") == iteration):
        return run / "selected.pt"
    raise UserInputError(f"--iterations {iteration}: {run} has no snapshot of that iteration "
                         f"({snap} is missing; snapshots are not committed)")


def paired(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Each candidate's mean score and SE, and its difference from the best mean, paired by repeat."""
    best = max(rows, key=lambda r: r["score"])
    out = []
    for r in rows:
        scenes = {k: v["score"] for k, v in r.items() if isinstance(v, dict) and "repeats" in v}
        m, se = select.mean_se([a - b for a, b in zip(r["scores"], best["scores"], strict=True)])
        out.append({"file": r["file"], "iteration": r["iteration"], "samples": r["samples"],
                    "score": r["score"], "score_se": r["score_se"], "scores": r["scores"], "minus_best": m,
                    "minus_best_se": se, "by_scene": scenes})
    return out


def report(run: Path, name: str, rows: list[dict[str, Any]], repeats: int, argv: list[str]) -> str:
    lines = [f"# Selection noise: {run.name} ({name})", "",
             f"`python experiments/train/selection_noise.py {' '.join(argv)}`", "",
             f"Each candidate flown {repeats} times (select's `--repeats`; repeat k: the stage-2 field's "
             "layouts and the sampled actions' noise of seeds 2k and 2k+1, the same for every candidate; the "
             "mean action in a fixed layout flies the same every time). Score: arrivals minus collisions, "
             "summed over the training scenes, as train.select scores.", "",
             "| iteration | samples | score (mean ± SE) | per repeat | − best (paired) | per scene |",
             "|---|---|---|---|---|---|"]
    for r in rows:
        scenes = ", ".join(f"{k} {v:+.2f}" for k, v in r["by_scene"].items())
        name = r["iteration"] if r["file"].startswith("snapshots/") else f"{r['iteration']}: `{r['file']}`"
        lines.append(f"| {name} | {r['samples']:,} | {r['score']:+.3f} ± {r['score_se']:.3f} | "
                     + " ".join(f"{x:+.2f}" for x in r["scores"])
                     + f" | {r['minus_best']:+.3f} ± {r['minus_best_se']:.3f} | {scenes} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    ours, rest = (argv[:argv.index("--")], argv[argv.index("--") + 1:]) if "--" in argv else (argv, [])
    ap = argparse.ArgumentParser(prog="python experiments/train/selection_noise.py", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", type=Path)
    ap.add_argument("--iterations", type=int, nargs="+", required=True)
    ap.add_argument("--files", type=Path, nargs="+", default=[], metavar="FILE",
                    help="policy files flown beside the iterations (e.g. experiments/train/average.py's)")
    ap.add_argument("--repeats", type=int, default=4)
    ap.add_argument("--name", required=True)
    ap.add_argument("--out", type=Path, default=HERE)
    args = ap.parse_args(ours)
    given: dict[str, str] = {}
    try:
        if args.repeats < 2:
            raise UserInputError(f"--repeats {args.repeats}: a standard error needs at least 2")
        if not (args.run / "policy.pt").is_file():
            raise UserInputError(f"{args.run}: no policy.pt (not a training run folder)")
        with tempfile.TemporaryDirectory() as tmp:
            scratch = Path(tmp) / args.run.name
            (scratch / "snapshots").mkdir(parents=True)
            for it in dict.fromkeys(args.iterations):
                shutil.copyfile(snapshot(args.run, it), scratch / "snapshots" / f"iter{it:05d}.pt")
            # select flies a run's policy_stage*.pt files (but stage 1's) beside its snapshots
            for k, f in enumerate(args.files):
                if not f.is_file():
                    raise UserInputError(f"--files {f}: no such policy file")
                given[f"policy_stage_file{k}.pt"] = str(f)
                shutil.copyfile(f, scratch / f"policy_stage_file{k}.pt")
            opts = ["--repeats", str(args.repeats), "--top", "0", "--like", str(args.run / "policy.pt")]
            if select.main([str(scratch), *opts, *rest]):
                return 2
            result = json.loads((scratch / select.SELECTION).read_text())
    except UserInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    for c in result["candidates"]:
        c["file"] = given.get(c["file"], c["file"])
    result["selected"] = given.get(result["selected"], result["selected"])
    rows = paired(result["candidates"])
    args.out.mkdir(parents=True, exist_ok=True)
    stem = args.out / f"selection_noise_{args.name}"
    stem.with_suffix(".json").write_text(json.dumps({"argv": argv, "selection": result, "rows": rows},
                                                    indent=1) + "\n")
    stem.with_suffix(".md").write_text(report(args.run, args.name, rows, args.repeats, argv))
    print(stem.with_suffix(".md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
