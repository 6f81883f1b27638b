"""Wall time of `python -m cacda_bench.eval scene2 --trials 20 --methods ...` on this machine.

    python experiments/eval_speed/bench_eval.py [--methods nh-orca] [--repeats 3]

Runs the CLI end to end (process start, numba cache load, trials in parallel on all cores,
outputs) `--repeats` times and reports the median wall time beside the load average, writing
experiments/eval_speed/results.{json,md}. The 80-trial Gazebo + PX4 SITL equivalent at real time
needs >= 30 min (4 x 20 trials of >= 22 s each).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

OUT = Path(__file__).resolve().parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--methods", nargs="+", default=["nh-orca"])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--trials", type=int, default=20)
    args = ap.parse_args()
    walls = []
    load = os.getloadavg()
    for _ in range(args.repeats):
        with tempfile.TemporaryDirectory() as d:
            cmd = [sys.executable, "-m", "cacda_bench.eval", "scene2", "--trials", str(args.trials),
                   "--methods", *args.methods, "--out", d, "--quiet"]
            t = time.perf_counter()
            subprocess.run(cmd, check=True)
            walls.append(time.perf_counter() - t)
    res = {"command": "python -m cacda_bench.eval scene2 --trials "
                      f"{args.trials} --methods {' '.join(args.methods)}",
           "wall_s": walls, "median_wall_s": statistics.median(walls), "cpu_count": os.cpu_count(),
           "load_avg_before": load, "bench": f"python experiments/eval_speed/bench_eval.py "
                                            f"--methods {' '.join(args.methods)} --repeats {args.repeats}"}
    tag = "_".join(args.methods)
    (OUT / f"results_{tag}.json").write_text(json.dumps(res, indent=2) + "\n")
    md = (f"# eval wall time: `{res['command']}`\n\nMeasured by `{res['bench']}`: median "
          f"{res['median_wall_s']:.1f} s over {args.repeats} runs on {os.cpu_count()} cores (load "
          f"average before: {', '.join(f'{x:.2f}' for x in load)}; other jobs were running: "
          "compare with care).\n")
    (OUT / f"results_{tag}.md").write_text(md)
    print(md)


if __name__ == "__main__":
    main()
