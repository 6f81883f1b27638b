"""What logging costs: one NH-ORCA trial of scene 2 with no logs, MCAP, Rerun, and both.

    python experiments/logging_cost/bench_logging.py      # writes experiments/logging_cost/results.{json,md}

Each configuration is timed --repeats times, interleaved, median wall time of `run_trial`
(the same flight in every case: logging does not change it, see tests/test_eval.py). Logging
at its default rates writes the scans the policy consumes (10 Hz, 512 beams), 50 Hz poses and the
ULog-rate autopilot topics; `--log-full-scans` (the last row) adds every 25 ms scan (1025 beams),
which also costs the casting of the scans the policy does not consume.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import tempfile
import time
from pathlib import Path

from cacda_bench.eval.runner import TrialSpec, run_trial
from cacda_bench.sim.bench import BenchConfig

OUT = Path(__file__).resolve().parent


def timed(log: tuple[str, ...], full_scans: bool) -> float:
    with tempfile.TemporaryDirectory() as d:
        spec = TrialSpec("scene2", "nh-orca", 0, 0, d if log else None, log, "save", full_scans)
        t = time.perf_counter()
        run_trial(spec, BenchConfig(full_scan_rate=full_scans and not log))
        return time.perf_counter() - t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    cases = {"none": ((), False), "mcap": (("mcap",), False), "rerun": (("rerun",), False),
             "mcap+rerun": (("mcap", "rerun"), False), "mcap+rerun, every scan": (("mcap", "rerun"), True)}
    timed((), False)
    res: dict[str, list[float]] = {k: [] for k in cases}
    for _ in range(args.repeats):
        for k, (log, full) in cases.items():
            res[k].append(timed(log, full))
    med = {k: statistics.median(v) for k, v in res.items()}
    row = {k: {"median_s": v, "over_none": v / med["none"]} for k, v in med.items()}
    meta = {"command": f"python experiments/logging_cost/bench_logging.py --repeats {args.repeats}",
            "load_avg": os.getloadavg(), "statistic": f"median of {args.repeats} interleaved"}
    (OUT / "results.json").write_text(json.dumps({"config": meta, "result": row}, indent=2) + "\n")
    lines = ["# Logging cost, one NH-ORCA trial of scene 2", "",
             f"Command: `{meta['command']}`; {meta['statistic']}; load average {meta['load_avg']}.", "",
             "| logs | wall s | ÷ no logging |", "|---|---|---|"]
    for k, v in row.items():
        lines.append(f"| {k} | {v['median_s']:.2f} | {v['over_none']:.2f} |")
    (OUT / "results.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
