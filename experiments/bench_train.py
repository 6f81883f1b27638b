"""Trainer throughput: the 2-D environment, the PPO update against the network's raw training
throughput, and one Algorithm-1 iteration, measured in the same run.

    python experiments/bench_train.py            # writes experiments/train_speed/results.{json,md}
    python experiments/bench_train.py --baseline 4c2ab27   # this tree's training speed over a commit's

With --baseline REV: whole stage-2 iterations (experiments/train_speed/iterations.py) of this tree
and of REV (checked out in a temporary git worktree), alternating, each in its own one-thread
process, --repeats times; the ratio of the medians of samples per CPU second (steadier than wall
time where other work shares the machine; both are recorded) is written to
train_speed/baseline.{json,md}.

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


def against_baseline(rev: str, repeats: int, iterations: int, out: Path) -> None:
    """This tree's stage-2 samples/s over REV's, measured alternately in one run."""
    import subprocess
    import tempfile

    root = Path(__file__).resolve().parents[1]
    script = root / "experiments" / "train_speed" / "iterations.py"
    sha = subprocess.run(["git", "rev-parse", rev], cwd=root, capture_output=True, text=True,
                         check=True).stdout.strip()
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True,
                          check=True).stdout.strip()
    dirty = bool(subprocess.run(["git", "status", "--porcelain", "cacda_bench"], cwd=root,
                                capture_output=True, text=True, check=True).stdout.strip())
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "base"
        subprocess.run(["git", "worktree", "add", "--detach", str(base), sha], cwd=root, check=True,
                       capture_output=True)
        try:
            runs: dict[str, list[float]] = {"this": [], "baseline": []}
            wall: dict[str, list[float]] = {"this": [], "baseline": []}
            for r in range(repeats):
                sides = [("this", root), ("baseline", base)]
                for name, tree in sides if r % 2 == 0 else sides[::-1]:
                    env = {**os.environ, "PYTHONPATH": str(tree)}
                    res = subprocess.run(["python", str(script), "--iterations", str(iterations)], cwd=tree,
                                         env=env, capture_output=True, text=True, check=True)
                    out_row = json.loads(res.stdout.strip().splitlines()[-1])
                    runs[name].append(out_row["samples_per_cpu_s"])
                    wall[name].append(out_row["samples_per_s"])
                    print(name, f"{runs[name][-1]:.1f} samples/CPU s, {wall[name][-1]:.1f} samples/s",
                          flush=True)
        finally:
            subprocess.run(["git", "worktree", "remove", "--force", str(base)], cwd=root, check=False)
    med = {k: statistics.median(v) for k, v in runs.items()}
    ratio = med["this"] / med["baseline"]
    cmd = f"python experiments/bench_train.py --baseline {rev} --repeats {repeats} --iterations {iterations}"
    meta = {"command": cmd, "this": head + (" + uncommitted changes" if dirty else ""), "baseline": sha,
            "statistic": f"median of {repeats}, sides alternating", "load_avg_at_end": os.getloadavg(),
            "samples_per_cpu_s": runs, "samples_per_wall_s": wall, "median": med, "ratio": ratio,
            "wall_ratio": statistics.median(wall["this"]) / statistics.median(wall["baseline"])}
    out.mkdir(parents=True, exist_ok=True)
    (out / "baseline.json").write_text(json.dumps(meta, indent=2) + "\n")
    lines = ["# Stage-2 training speed against a baseline commit", "",
             f"Command: `{cmd}`; {meta['statistic']}; one thread per process; load average at end "
             f"{tuple(round(x, 2) for x in meta['load_avg_at_end'])}.", "",
             f"This tree: {meta['this']}; baseline: {sha}.", "",
             "| side | samples per CPU s (each repeat) | median | samples per wall s (each repeat) |",
             "|---|---|---|---|"]
    for k in ("this", "baseline"):
        lines.append(f"| {k} | {', '.join(f'{v:.1f}' for v in runs[k])} | {med[k]:.1f} | "
                     f"{', '.join(f'{v:.1f}' for v in wall[k])} |")
    lines += ["", f"**Ratio (CPU time): {ratio:.2f}x**; by wall time {meta['wall_ratio']:.2f}x"]
    (out / "baseline.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--baseline", metavar="REV", default=None,
                    help="compare whole stage-2 iterations with this commit's instead")
    ap.add_argument("--iterations", type=int, default=5, help="timed iterations per process (--baseline)")
    ap.add_argument("--envs", type=int, default=8)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args()
    if args.baseline is not None:
        against_baseline(args.baseline, args.repeats, args.iterations, args.out)
        return
    torch.set_num_threads(args.threads)
    cfg = PPOConfig(bf16=True)  # the bf16 autocast this benchmark measured (2026-12-15)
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
        "stage2_samples_per_hour": tr.cfg.stage.t_max / med["iteration"] * 3600.0,
    }
    meta = {"command": f"python experiments/bench_train.py --envs {args.envs} --repeats {args.repeats} "
                       f"--threads {args.threads}", "threads": args.threads, "envs": args.envs,
            "t_max": tr.cfg.stage.t_max, "statistic": f"median of {args.repeats}",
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
