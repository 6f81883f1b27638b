"""The leaderboard from `run.sh`'s flights: per family, the methods ranked (fewest collisions, then most
arrivals, then shortest time), and a figure of collisions against density (UAVs, pillars, movers,
polygons) a reader grasps at a glance.

    python experiments/generalization/leaderboard.py [--runs experiments/generalization/runs]
    -> experiments/generalization/leaderboard.md, density.png, and results/POINT/ (each grid point's
       results.json, results.md and config.json, copied from the ignored runs/ folder for git)
"""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

from cacda_bench.eval.report import read_results

HERE = Path(__file__).resolve().parent
DENSITY = {"swap": ("n", "UAVs"), "pillars": ("pillars", "pillars"),
           "crossing": ("movers", "moving cylinders"), "polygons": ("count", "polygons")}


def collect(runs: Path) -> dict[str, list[tuple[float, str, dict]]]:
    """{family: [(density, folder, aggregates)]} from every results.json under `runs`."""
    out: dict[str, list[tuple[float, str, dict]]] = {}
    for f in sorted(runs.glob("*/results.json")):
        res = read_results(f)
        fam = res.get("family")
        if not fam:
            continue
        key, _ = DENSITY[fam["name"]]
        out.setdefault(fam["name"], []).append((float(fam["params"][key]), f.parent.name, res["aggregates"]))
    for rows in out.values():
        rows.sort()
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=Path, default=HERE / "runs")
    args = ap.parse_args()
    data = collect(args.runs)
    if not data:
        print(f"no family results under {args.runs}; run experiments/generalization/run.sh first")
        return 2
    lines = ["# Leaderboard: the methods over scene families", "",
             "`bash experiments/generalization/run.sh` then "
             "`python experiments/generalization/leaderboard.py`. "
             "Per family, summed over its densities: mean ANC per scene, arrival rate, mean arrival time; "
             "ranked by fewest collisions, then most arrivals, then shortest time.", ""]
    for fam, rows in data.items():
        methods = sorted({m for _, _, agg in rows for m in agg})
        total = {}
        for m in methods:
            cells = [agg[m] for _, _, agg in rows if m in agg]
            k = len(cells)
            total[m] = (sum(c["anc"] for c in cells) / k, sum(c["arrival_rate"] for c in cells) / k,
                        sum(c["time"] for c in cells) / k, sum(c["scenes"] for c in cells))
        order = sorted(methods, key=lambda m: (total[m][0], -total[m][1], total[m][2]))
        lines += [f"## {fam} ({', '.join(f for _, f, _ in rows)})", "",
                  "| rank | method | scenes | ANC | arrived | time (s) |", "|---|---|---|---|---|---|"]
        lines += [f"| {k + 1} | {m} | {total[m][3]} | {total[m][0]:.2f} | {100 * total[m][1]:.0f} % | "
                  f"{total[m][2]:.2f} |" for k, m in enumerate(order)]
        lines += ["", f"Per {DENSITY[fam][1][:-1] if DENSITY[fam][1].endswith('s') else DENSITY[fam][1]} "
                  "count: ANC (UAV-UAV + UAV-obstacle), arrival rate, median of the scenes' minimum "
                  "separation (m).", "",
                  "| " + DENSITY[fam][1] + " | " + " | ".join(order) + " |",
                  "|---|" + "---|" * len(order)]
        for d, folder, agg in rows:
            cells = [f"{agg[m]['anc']:.2f} ({agg[m]['uav_uav']:.2f} + {agg[m]['uav_obstacle']:.2f}), "
                     f"{100 * agg[m]['arrival_rate']:.0f} %, {agg[m]['min_separation']['median']:.2f}"
                     if m in agg else "-" for m in order]
            lines.append(f"| {d:g} (`{folder}`) | " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["Each grid point's results (every scene's trial, the worst seeds with the command that flies "
              "each again): `results/POINT/results.json`, `results.md`.", ""]
    (HERE / "leaderboard.md").write_text("\n".join(lines) + "\n")
    for f in sorted(args.runs.glob("*/results.json")):
        dst = HERE / "results" / f.parent.name
        dst.mkdir(parents=True, exist_ok=True)
        for name in ("results.json", "results.md", "config.json"):
            if (f.parent / name).is_file():
                shutil.copy2(f.parent / name, dst / name)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(data), figsize=(4 * len(data), 3.4), squeeze=False)
    for ax, (fam, rows) in zip(axes[0], data.items(), strict=True):
        methods = sorted({m for _, _, agg in rows for m in agg})
        for m in methods:
            pts = [(d, agg[m]["anc"]) for d, _, agg in rows if m in agg]
            ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", label=m)
        ax.set_title(fam)
        ax.set_xlabel(DENSITY[fam][1])
        ax.set_ylabel("collisions per scene (ANC)")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(HERE / "density.png", dpi=110)
    print((HERE / "leaderboard.md").read_text())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
