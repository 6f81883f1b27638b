"""NH-ORCA's open constants measured on layouts that are not scenes 1-3 (layouts.py), and after the
choice on scenes 1-2: each variant flies every layout of each family once on the full bench.

    python experiments/nh_orca/measure.py --seeds 12 --variant default --variant D=0.5 ...
    (a variant: `default`, or comma-separated NhOrcaConfig fields, e.g. `effective_distance=0.5,margin=0.1`;
     `tracking` flies the tracking-polygon method)

Writes a markdown table (stdout, and --out FILE.md with a FILE.json beside it): per variant and family,
mean ANC (UAV-UAV + UAV-obstacle), UAV-obstacle contacts, arrival rate, mean arrival time of the
arrived, the trials where a UAV did not arrive, LP3 fallbacks and clipped commands per 1000 decisions.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from multiprocessing import Pool
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from layouts import FAMILIES, layouts

from cacda_bench.eval.report import write_json
from cacda_bench.eval.runner import TrialSpec, run_trial
from cacda_bench.model.scene import SceneSpec, load_scene
from cacda_bench.policies.orca import NhOrcaConfig, NhOrcaPolicy, TrackingOrcaPolicy


def config(variant: str) -> NhOrcaConfig | None:
    if variant in ("default", "tracking"):
        return NhOrcaConfig() if variant == "default" else None
    kw: dict[str, object] = {}
    fields = {f.name: f.type for f in dataclasses.fields(NhOrcaConfig)}
    for item in variant.split(","):
        k, _, v = item.partition("=")
        if k not in fields:
            raise SystemExit(f"--variant {variant}: unknown NhOrcaConfig field {k!r}")
        kw[k] = v if fields[k] in (str, "str") else float(v)
        if k == "max_neighbors":
            kw[k] = int(float(v))
    return NhOrcaConfig(**kw)  # type: ignore[arg-type]


def _fly(job: tuple[str, SceneSpec, int]) -> dict:
    variant, scene, seed = job
    cfg = config(variant)
    pol = TrackingOrcaPolicy(scene) if cfg is None else NhOrcaPolicy(scene, cfg)
    out = run_trial(TrialSpec(scene, "nh-orca", seed, 0), policy=pol)
    m = out.metrics
    decisions = max(1, int(np.sum(np.isfinite(out.tracks[:, :, 0]))))
    return {"variant": variant, "scene": scene.name, "seed": seed, "anc": m["anc"],
            "uav_obstacle": m["uav_obstacle"],
            "success_rate": m["success_rate"], "time": m["time"], "min_separation": m["min_separation"],
            "jerk": m["jerk"], "jerk_xy": m["jerk_xy"], "lp3_per_1000": 1000 * m["lp3_fallbacks"] / decisions,
            "clipped_per_1000": 1000 * m["clipped_commands"] / decisions}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, default=12, help="layouts per family")
    ap.add_argument("--first-seed", type=int, default=0, help="their seeds: FIRST..FIRST+N-1")
    ap.add_argument("--families", nargs="*", default=list(FAMILIES))
    ap.add_argument("--scenes", nargs="*", default=[], help="bench scenes flown too (after the choice)")
    ap.add_argument("--trials", type=int, default=4, help="trials (seeds) per bench scene")
    ap.add_argument("--variant", action="append", default=[])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args()
    variants = args.variant or ["default"]
    for v in variants:
        config(v)
    groups: dict[str, list[SceneSpec]] = {f: layouts(f, range(args.first_seed, args.first_seed + args.seeds))
                                         for f in args.families}
    jobs = [(v, s, 0) for v in variants for f in args.families for s in groups[f]]
    for name in args.scenes:
        sc = load_scene(name)
        groups[name] = [sc]
        jobs += [(v, sc, k) for v in variants for k in range(args.trials)]
    with Pool(args.workers) as pool:
        rows = pool.map(_fly, jobs, chunksize=1)
    fam_of = {s.name: f for f, ss in groups.items() for s in ss}
    lines = [f"`{' '.join(['python experiments/nh_orca/measure.py', *sys.argv[1:]])}`", "",
             "| variant | layouts | trials | ANC | UAV-obstacle | arrived | time (s) | unfinished trials "
             "| min sep (m) | jerk_xy | LP3 /1000 | clipped /1000 |", "|---" * 12 + "|"]
    for v in variants:
        for f in groups:
            r = [x for x in rows if x["variant"] == v and fam_of[x["scene"]] == f]
            t = [x["time"] for x in r if np.isfinite(x["time"])]
            lines.append(
                f"| {v} | {f} | {len(r)} | {np.mean([x['anc'] for x in r]):.2f} | "
                f"{np.mean([x['uav_obstacle'] for x in r]):.2f} | "
                f"{100 * np.mean([x['success_rate'] for x in r]):.0f} % | "
                f"{np.mean(t) if t else float('nan'):.2f} | {sum(x['success_rate'] < 1 for x in r)} | "
                f"{min(x['min_separation'] for x in r):.2f} | {np.mean([x['jerk_xy'] for x in r]):.2f} | "
                f"{np.mean([x['lp3_per_1000'] for x in r]):.1f} | "
                f"{np.mean([x['clipped_per_1000'] for x in r]):.0f} |")
    text = "\n".join(lines) + "\n"
    print(text)
    if args.out:
        args.out.write_text(text)
        write_json(args.out.with_suffix(".json"), rows)


if __name__ == "__main__":
    main()
