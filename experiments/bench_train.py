"""Trainer throughput: the 2-D environment, the PPO update against the network's raw training
throughput, and one Algorithm-1 iteration, measured in the same run.

    python experiments/bench_train.py            # writes experiments/train_speed/results.{json,md}

- env: agent-steps/s of `Sim2D` (stage2, 12 UAVs x --envs environments, 512-beam LiDAR),
  numba-parallel over environments on all cores;
- raw network: samples/s of plain forward+backward+Adam steps of the full actor and critic on
  minibatches of 1024 (bf16 autocast), i.e. 30 epochs' worth of work per sample;
- update: samples/s of `ppo.update` (Algorithm 1 lines 10-27) on a collected batch;
- iteration: wall time of one rollout + update of T_max samples.
Each is the median of --repeats.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from pathlib import Path

import numpy as np
import torch

from cacda_bench.policies.network import ActorCritic
from cacda_bench.train.ppo import PPOConfig, update
from cacda_bench.train.sim2d import Sim2D, Sim2DConfig
from cacda_bench.train.trainer import TrainConfig, Trainer

OUT = Path(__file__).resolve().parent / "train_speed"


def env_speed(envs: int, steps: int) -> float:
    sim = Sim2D(Sim2DConfig(scene="stage2", n_envs=envs))
    act = np.tile([0.8, 0.2], (sim.E, sim.N, 1))
    sim.step(act)
    t = time.perf_counter()
    for _ in range(steps):
        sim.step(act)
        sim.observation()
        for e in np.nonzero(sim.finished())[0]:
            sim.reset_env(int(e))
    return steps * sim.E * sim.N / (time.perf_counter() - t)


def raw_network(n: int, epochs_pi: int, epochs_v: int, mb: int) -> float:
    m = ActorCritic()
    opt_a = torch.optim.Adam(m.actor.parameters(), 5e-5)
    opt_c = torch.optim.Adam(m.critic.parameters(), 1e-3)
    lid, low, tgt = torch.rand(n, 3, 512) * 5, torch.randn(n, 6), torch.randn(n, 2)
    t = time.perf_counter()
    for tower, opt, epochs in ((m.actor, opt_a, epochs_pi), (m.critic, opt_c, epochs_v)):
        for _ in range(epochs):
            for i in range(0, n, mb):
                with torch.autocast("cpu", dtype=torch.bfloat16):
                    out = tower(lid[i:i + mb], low[i:i + mb]).float()
                loss = ((out - tgt[i:i + mb, :out.shape[1]]) ** 2).mean()
                opt.zero_grad(set_to_none=True)
                loss.backward()
                opt.step()
    return n / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--envs", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    cfg = PPOConfig(bf16=True)  # the bf16 autocast this benchmark measured (session 3)
    tr = Trainer(TrainConfig(method="cacda-drl", budget=10**9, n_envs=args.envs, threads=args.threads),
                 args.out / "scratch")
    res: dict[str, list[float]] = {"env": [], "raw": [], "update": [], "iteration": []}
    env_speed(args.envs, 5)
    for _ in range(args.repeats):
        res["env"].append(env_speed(args.envs, 200))
        t0 = time.perf_counter()
        batch, _ = tr.rollout()
        t1 = time.perf_counter()
        update(tr.model, tr.opt_pi, tr.opt_v, batch, tr.beta, cfg, tr.gen)
        t2 = time.perf_counter()
        res["update"].append(len(batch) / (t2 - t1))
        res["iteration"].append(t2 - t0)
        # same work as update's passes: E_pi + E_v epochs (an upper bound when the KL stops early)
        res["raw"].append(raw_network(len(batch), cfg.epochs_pi, cfg.epochs_v, cfg.minibatch))
    med = {k: statistics.median(v) for k, v in res.items()}
    row = {
        "env_agent_steps_per_s": med["env"],
        "raw_network_samples_per_s": med["raw"],
        "update_samples_per_s": med["update"],
        "update_over_raw": med["update"] / med["raw"],
        "iteration_wall_s": med["iteration"],
        "stage2_samples_per_hour": cfg.t_max / med["iteration"] * 3600.0,
    }
    meta = {"command": f"python experiments/bench_train.py --envs {args.envs} --repeats {args.repeats} "
                       f"--threads {args.threads}", "threads": args.threads, "envs": args.envs,
            "t_max": cfg.t_max, "statistic": f"median of {args.repeats}",
            "cpu_count": os.cpu_count(), "load_avg_at_start": os.getloadavg()}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "results.json").write_text(json.dumps({"config": meta, "result": row}, indent=2) + "\n")
    lines = ["# Trainer throughput", "", f"Command: `{meta['command']}`; {meta['statistic']}; "
             f"load average at start {tuple(round(x, 2) for x in meta['load_avg_at_start'])}.", "",
             "| quantity | value |", "|---|---|"]
    for k, v in row.items():
        lines.append(f"| {k} | {v:,.3g} |")
    (args.out / "results.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
