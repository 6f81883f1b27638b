"""What logging costs: one trial of scene 2 with no logs, MCAP, Rerun, and both, per method.

    python experiments/logging_cost/bench_logging.py [--repeats 9] [--methods nh-orca cacda-crl]
        -> experiments/logging_cost/results.{json,md}

Each configuration is timed --repeats times, interleaved (none, mcap, rerun, both, every scan,
then in reverse order), as the wall time and the process CPU time of `run_trial` (the same
flight in every case: logging does not
change it, see tests/test_eval.py). The figure is the median over repeats of each repeat's ratio
to its own no-logging run, with the range beside it: this shared machine drifts by tens of
percent between repeats, and a ratio within one repeat cancels most of that. Logging at its
default rates writes the scans the policy consumes (10 Hz, 512 beams), 50 Hz poses and the
autopilot topics at PX4's default logger rates; `--log-full-scans` (the last row) adds every
25 ms scan (1025 beams), which also costs the casting of the scans the policy does not consume.
NH-ORCA's trial is the cheapest (no network), so logging weighs most on it. Torch runs on one
thread, as in eval's worker processes.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

from cacda_bench.errors import UserInputError
from cacda_bench.eval.runner import TrialSpec, run_trial
from cacda_bench.policies.learned import LearnedPolicy
from cacda_bench.sim.bench import BenchConfig

OUT = Path(__file__).resolve().parent
CASES = {"none": ((), False), "mcap": (("mcap",), False), "rerun": (("rerun",), False),
         "mcap+rerun": (("mcap", "rerun"), False), "mcap+rerun, every scan": (("mcap", "rerun"), True)}


def timed(method: str, log: tuple[str, ...], full_scans: bool) -> tuple[float, float]:
    """Wall time and CPU time (all of the process's threads: the log writers' included)."""
    with tempfile.TemporaryDirectory() as d:
        spec = TrialSpec("scene2", method, 0, 0, d if log else None, log, "save", full_scans)
        t, c = time.perf_counter(), time.process_time()
        run_trial(spec, BenchConfig(full_scan_rate=full_scans and not log))
        return time.perf_counter() - t, time.process_time() - c


def measure(method: str, repeats: int) -> dict[str, dict[str, float]]:
    timed(method, (), False)  # warm caches and compiled code
    wall: dict[str, list[float]] = {k: [] for k in CASES}
    cpu: dict[str, list[float]] = {k: [] for k in CASES}
    for r in range(repeats):
        order = list(CASES) if r % 2 == 0 else list(CASES)[::-1]  # no case always runs first
        for k in order:
            w, c = timed(method, *CASES[k])
            wall[k].append(w)
            cpu[k].append(c)
    out = {}
    for k in CASES:
        ratios = [a / b for a, b in zip(wall[k], wall["none"], strict=True)]
        cratios = [a / b for a, b in zip(cpu[k], cpu["none"], strict=True)]
        out[k] = {"median_s": statistics.median(wall[k]), "ratio_median": statistics.median(ratios),
                  "ratio_min": min(ratios), "ratio_max": max(ratios),
                  "cpu_median_s": statistics.median(cpu[k]), "cpu_ratio_median": statistics.median(cratios)}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--methods", nargs="+", default=["nh-orca", "cacda-crl"])
    args = ap.parse_args(argv)
    import torch

    torch.set_num_threads(1)  # as eval runs its trials (one thread per worker process)
    try:
        for m in args.methods:
            if m != "nh-orca":
                LearnedPolicy(m)
    except UserInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    res = {m: measure(m, args.repeats) for m in args.methods}
    given = argv if argv is not None else sys.argv[1:]
    cmd = "python experiments/logging_cost/bench_logging.py " + " ".join(given)
    meta = {"command": cmd.strip(), "repeats": args.repeats, "load_avg_after": os.getloadavg(),
            "statistic": "median over repeats of (wall time with logs / wall time without, same repeat)"}
    (OUT / "results.json").write_text(json.dumps({"config": meta, "result": res}, indent=2) + "\n")
    load = tuple(round(x, 2) for x in meta["load_avg_after"])
    lines = ["# Logging cost, one trial of scene 2", "",
             f"Command: `{meta['command']}`; {meta['statistic']}, {args.repeats} interleaved repeats; "
             f"load average after {load}.", ""]
    for m, row in res.items():
        lines += [f"## {m} (no-logging trial: {row['none']['median_s']:.2f} s median)", "",
                  "| logs | wall s (median) | wall ÷ no logging, median (range) | CPU s (median) "
                  "| CPU ÷ no logging, median |", "|---|---|---|---|---|"]
        for k, v in row.items():
            lines.append(f"| {k} | {v['median_s']:.2f} | {v['ratio_median']:.2f} "
                         f"({v['ratio_min']:.2f}–{v['ratio_max']:.2f}) | {v['cpu_median_s']:.2f} "
                         f"| {v['cpu_ratio_median']:.2f} |")
        lines.append("")
    (OUT / "results.md").write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
