"""Does Table 5 come back when it is run again, on another machine? The committed trials against a rerun.

    for s in scene1 scene2 scene3; do python -m cacda_bench.eval $s --trials 20 --quiet --out RUN/$s; done
    python experiments/table5/reproduce.py RUN [--name NAME]
        -> experiments/table5/reproduce[_NAME].json, reproduce[_NAME].md

For every scene and method: whether the rerun flew the same policy files (sha256), how many trials came
back identical (every metric), the ANC and arrival share of each, how many UAVs changed between
arriving and not, and the arrival time's change for the UAVs that arrived in both.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
from pathlib import Path

import numpy as np

from cacda_bench.eval.report import read_results

HERE = Path(__file__).resolve().parent
SCENES = ("scene1", "scene2", "scene3")


def _load(folder: Path, scene: str) -> dict:
    f = folder / scene / "results.json"
    if not f.is_file():
        raise SystemExit(f"error: {f}: no such file (run eval into {folder / scene} first)")
    return read_results(f)


def _machine() -> dict:
    """The rerun's CPU and the libraries whose kernels the learned policies' floats go through."""
    import torch

    cpu = platform.machine()
    info = Path("/proc/cpuinfo")
    if info.is_file():
        names = [ln.split(":", 1)[1].strip() for ln in info.read_text().splitlines()
                 if ln.startswith("model name")]
        cpu = names[0] if names else cpu
    return {"cpu": cpu, "python": platform.python_version(), "torch": torch.__version__,
            "numpy": np.__version__}


def compare(a: dict, b: dict) -> dict:
    out = {}
    for m, ma in a["methods"].items():
        if m not in b["methods"]:
            continue
        ta, tb = ma["trials"], b["methods"][m]["trials"]
        at = np.array([t["arrival_times"] for t in ta], dtype=float)
        bt = np.array([t["arrival_times"] for t in tb], dtype=float)
        both = np.isfinite(at) & np.isfinite(bt)
        dt = np.abs(at - bt)[both]
        out[m] = {
            "same_policy": a["policies"].get(m, {}).get("sha256") == b["policies"].get(m, {}).get("sha256"),
            "trials": len(ta),
            "identical": sum(json.dumps(x, sort_keys=True) == json.dumps(y, sort_keys=True)
                             for x, y in zip(ta, tb, strict=True)),
            "anc": [float(np.mean([t["uav_uav"] + t["uav_obstacle"] for t in ts])) for ts in (ta, tb)],
            "arrived": [float(np.mean(np.isfinite(x))) for x in (at, bt)],
            "flipped": int(np.sum(np.isfinite(at) != np.isfinite(bt))), "uavs": int(at.size),
            "time_change_median": float(np.median(dt)) if dt.size else None,
            "time_change_max": float(dt.max()) if dt.size else None}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", type=Path, help="the rerun's folder, holding scene1/ scene2/ scene3/ of eval")
    ap.add_argument("--name", default="")
    args = ap.parse_args(argv)
    if not args.run.is_dir():
        ap.error(f"{args.run}: no such folder")
    res = {"machine": _machine(),
           "scenes": {s: compare(_load(HERE, s), _load(args.run, s)) for s in SCENES}}
    stem = "reproduce" + (f"_{args.name}" if args.name else "")
    (HERE / f"{stem}.json").write_text(json.dumps(res, indent=1) + "\n")
    lines = ["# Table 5 run again: the committed trials against a rerun", "",
             "`for s in scene1 scene2 scene3; do python -m cacda_bench.eval $s --trials 20 --quiet "
             "--out RUN/$s; done; python experiments/table5/reproduce.py RUN"
             + (f" --name {args.name}`" if args.name else "`"), "",
             f"Rerun on: {res['machine']['cpu']}, Python {res['machine']['python']}, torch "
             f"{res['machine']['torch']}, numpy {res['machine']['numpy']}.", "",
             "| scene | method | same files | trials identical | ANC committed → rerun | arrived committed "
             "→ rerun | UAVs that changed arriving / not | arrival-time change, median / max (s) |",
             "|---|---|---|---|---|---|---|---|"]
    for s, ms in res["scenes"].items():
        for m, c in ms.items():
            tc = ("–" if c["time_change_median"] is None
                  else f"{c['time_change_median']:.2f} / {c['time_change_max']:.2f}")
            same = "yes" if c["same_policy"] else "no"
            lines.append(f"| {s} | {m} | {same} | {c['identical']}/{c['trials']} | "
                         f"{c['anc'][0]:.2f} → {c['anc'][1]:.2f} | "
                         f"{c['arrived'][0]:.0%} → {c['arrived'][1]:.0%} | {c['flipped']}/{c['uavs']} | "
                         f"{tc} |")
    (HERE / f"{stem}.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
