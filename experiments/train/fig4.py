"""Fig. 4 from the shipped runs (each method's `experiments/train/shipped.json` entry, else its own
folder): training reward against episodes, CRL's two stages beside DRL
(and PPO-NC), and the paper's comparison of final average rewards.

    python experiments/train/fig4.py [--last 20]  -> experiments/train/fig4.png, fig4.json

"Final average reward": the mean episode return over the last --last iterations of the last
stage of each run (the paper reports CACDA-CRL's final average reward 44.9 % above CACDA-DRL's).
Runs are compared at the samples each has reached and, since those differ, at the samples all
have reached (`at_common_samples`: the last --last iterations up to the smallest run's samples);
fig4.json records both, and each stage's own final average (a stage in another 2-D model, e.g.
`stage2_world_lag_ring`, is scored in that model: its rewards do not compare with the others').
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

from cacda_bench.policies.learned import shipped_run
from cacda_bench.train.curves import load_metrics, plot_runs

HERE = Path(__file__).resolve().parent
RUNS = {k: shipped_run(m).name for k, m in (("CACDA-CRL", "cacda-crl"), ("CACDA-DRL", "cacda-drl"),
                                            ("PPO-NC", "ppo-nc"))}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--last", type=int, default=20)
    args = ap.parse_args(argv)
    runs = {k: HERE / v / "metrics.jsonl" for k, v in RUNS.items() if (HERE / v / "metrics.jsonl").exists()}
    plot_runs(runs, HERE / "fig4.png")
    out: dict[str, dict] = {}
    metrics = {name: load_metrics(path) for name, path in runs.items()}
    common = min(rows[-1]["samples_total"] for rows in metrics.values()) if metrics else 0

    def final(rows: list[dict], upto: float) -> float:
        rows = [r for r in rows if r["samples_total"] <= upto]
        tail = [r["episode_return_mean"] for r in rows if r["stage"] == rows[-1]["stage"]
                and math.isfinite(r["episode_return_mean"])][-args.last:]
        return float(np.mean(tail)) if tail else float("nan")

    for name, rows in metrics.items():
        out[name] = {"final_average_reward": final(rows, math.inf),
                     "samples": rows[-1]["samples_total"], "episodes": rows[-1]["episodes_total"],
                     "stage": rows[-1]["stage"], "iterations": len(rows),
                     "by_stage": {st: final([r for r in rows if r["stage"] == st], math.inf)
                                  for st in dict.fromkeys(r["stage"] for r in rows)},
                     "at_common_samples": {"samples": common, "final_average_reward": final(rows, common)}}
    if "CACDA-CRL" in out and "CACDA-DRL" in out:
        a, b = out["CACDA-CRL"]["final_average_reward"], out["CACDA-DRL"]["final_average_reward"]
        ca = out["CACDA-CRL"]["at_common_samples"]["final_average_reward"]
        cb = out["CACDA-DRL"]["at_common_samples"]["final_average_reward"]
        out["crl_over_drl_percent"] = {"ours": 100 * (a - b) / abs(b), "paper": 44.9,
                                       "ours_at_common_samples": 100 * (ca - cb) / abs(cb)}
        sa, sb = out["CACDA-CRL"]["by_stage"].get("stage2"), out["CACDA-DRL"]["by_stage"].get("stage2")
        if sa is not None and sb is not None and out["CACDA-CRL"]["stage"] != "stage2":
            out["crl_over_drl_percent"]["ours_stage2_unicycle"] = 100 * (sa - sb) / abs(sb)
    (HERE / "fig4.json").write_text(json.dumps(out, indent=2) + "\n")
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
