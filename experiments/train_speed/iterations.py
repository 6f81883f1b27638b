"""Stage-2 training throughput of whole trainer iterations (rollout, update, model selection), for
`bench_train.py --baseline`: run with the source tree to measure first on PYTHONPATH.

    python experiments/train_speed/iterations.py --iterations 5   # prints one JSON line

A cacda-drl run of the shipped runs' stage-2 models (world_lag motion, ring visibility), one thread,
seed 0, Table 2's T_max; the KL target is set out of reach so that every iteration runs all of
E_pi + E_v epochs (equal work on both sides whatever their KL rules). One warm-up iteration
(compilation), then `--iterations` timed ones with one model-selection evaluation among them;
reported per wall second and per CPU second of this process (one thread: the same on an idle core,
and the steadier where other work shares the machine).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import torch

from cacda_bench.train.ppo import PPOConfig
from cacda_bench.train.settings import StageSettings
from cacda_bench.train.trainer import TrainConfig, Trainer


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--iterations", type=int, default=5)
    args = ap.parse_args()
    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        cfg = TrainConfig(method="cacda-drl", budget=10**9, threads=1,
                          stage=StageSettings(motion="world_lag", visibility="ring"),
                          eval_every=args.iterations, checkpoint_every_s=1e9, ppo=PPOConfig(kl_target=1e9))
        tr = Trainer(cfg, Path(tmp))
        tr.run(max_iterations=1)
        s0, t0, c0 = tr.samples, time.perf_counter(), time.process_time()
        tr.run(max_iterations=args.iterations)
        dt, cpu = time.perf_counter() - t0, time.process_time() - c0
    n = tr.samples - s0
    print(json.dumps({"samples": n, "seconds": dt, "cpu_seconds": cpu, "samples_per_s": n / dt,
                      "samples_per_cpu_s": n / cpu}))


if __name__ == "__main__":
    main()
