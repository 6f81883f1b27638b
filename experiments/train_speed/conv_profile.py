"""Where the stage-2 update's time goes, and whether the LiDAR convolutions are worth rewriting.

    python experiments/train_speed/conv_profile.py [--batch 1024] [--repeats 9]

One torch thread, one Table-2 minibatch through the actor tower (forward + backward), as the PPO
update runs it 20 times per iteration. Reports (1) the share of that time spent in the
convolutions, the matrix products and the rest (torch.profiler, self time), and (2) the median time
of the same LiDAR features computed as stride-2 tap gathers and one matrix product per layer (the
im2col formulation) over `nn.Conv1d`'s, measured alternately in the same process, with the largest
difference of their outputs. Writes conv_profile.json and conv_profile.md beside this file.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from collections.abc import Callable
from pathlib import Path

import torch
from torch.nn import functional as F  # noqa: N812  (torch's own spelling)
from torch.profiler import ProfilerActivity, profile

from cacda_bench.policies.network import ActorCritic, Tower

HERE = Path(__file__).resolve().parent


def taps(x: torch.Tensor, k: int, n: int) -> torch.Tensor:
    """Stride-2 patches (B, n, k*C), tap-major, of a channels-last (B, L, C) tensor."""
    if x.shape[1] % 2:
        x = F.pad(x, (0, 0, 0, 1))
    b, length, c = x.shape
    eo = x.view(b, length // 2, 2, c)
    return torch.cat([eo[:, j // 2: j // 2 + n, j % 2] for j in range(k)], dim=2)


def gemm_features(t: Tower, x: torch.Tensor) -> torch.Tensor:
    assert t.conv1.bias is not None and t.conv2.bias is not None
    b = x.shape[0]
    n1 = (x.shape[2] + 2 - 5) // 2 + 1
    p = taps(F.pad(x, (1, 1)).transpose(1, 2), 5, n1).reshape(b * n1, -1)
    w1 = t.conv1.weight.permute(0, 2, 1).reshape(32, -1)
    h = torch.relu(torch.addmm(t.conv1.bias, p, w1.t())).view(b, n1, 32)
    n2 = (n1 + 2 - 3) // 2 + 1
    q = taps(F.pad(h, (0, 0, 1, 1)), 3, n2).reshape(b * n2, -1)
    w2 = t.conv2.weight.permute(0, 2, 1).reshape(32, -1)
    h2 = torch.relu(torch.addmm(t.conv2.bias, q, w2.t())).view(b, n2, 32)
    return h2.transpose(1, 2).reshape(b, -1)


def conv_features(t: Tower, x: torch.Tensor) -> torch.Tensor:
    return torch.relu(t.conv2(torch.relu(t.conv1(x)))).flatten(1)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--batch", type=int, default=1024)
    ap.add_argument("--repeats", type=int, default=9)
    args = ap.parse_args()
    torch.set_num_threads(1)
    torch.manual_seed(0)
    tower = ActorCritic(lidar=True).actor
    x = torch.rand(args.batch, 3, 512) - 0.5
    low = torch.randn(args.batch, 6)

    def step() -> None:
        tower(x * 5.0 + 2.5, low).sum().backward()

    for _ in range(3):
        step()
    with profile(activities=[ProfilerActivity.CPU]) as prof:
        for _ in range(args.repeats):
            step()
    shares: dict[str, float] = {"convolution": 0.0, "matrix products": 0.0, "other": 0.0}
    for ev in prof.key_averages():
        if ev.key.startswith("aten::"):
            kind = ("convolution" if "convolution" in ev.key else
                    "matrix products" if ev.key in ("aten::mm", "aten::addmm", "aten::bmm") else "other")
            shares[kind] += ev.self_cpu_time_total
    total = sum(shares.values())

    def feats_step(f: Callable[[Tower, torch.Tensor], torch.Tensor]) -> None:
        torch.relu(tower.fc_lidar(f(tower, x))).sum().backward()

    times: dict[str, list[float]] = {"nn.Conv1d": [], "im2col GEMM": []}
    fns = {"nn.Conv1d": conv_features, "im2col GEMM": gemm_features}
    for f in fns.values():
        feats_step(f)
    for _ in range(args.repeats):
        for name, f in fns.items():
            t0 = time.perf_counter()
            feats_step(f)
            times[name].append(time.perf_counter() - t0)
    with torch.no_grad():
        diff = float((conv_features(tower, x) - gemm_features(tower, x)).abs().max())
    med = {k: statistics.median(v) for k, v in times.items()}
    res = {"command": "python experiments/train_speed/conv_profile.py", "batch": args.batch,
           "repeats": args.repeats, "torch": torch.__version__, "load_average": os.getloadavg(),
           "update_time_share": {k: v / total for k, v in shares.items()},
           "lidar_tower_fwd_bwd_median_s": med,
           "im2col_over_conv1d_time": med["im2col GEMM"] / med["nn.Conv1d"],
           "max_abs_output_difference": diff}
    (HERE / "conv_profile.json").write_text(json.dumps(res, indent=1) + "\n")
    lines = ["# Where the actor update's time goes (one thread, one minibatch)", "",
             f"Command: `{res['command']}`; batch {args.batch}, median of {args.repeats}, load average "
             f"at end {tuple(round(v, 2) for v in res['load_average'])}.", "",
             "| part of the actor's forward + backward | share of time |", "|---|---|"]
    lines += [f"| {k} | {v:.0%} |" for k, v in res["update_time_share"].items()]
    lines += ["", "| LiDAR features (forward + backward) | time over nn.Conv1d's |", "|---|---|",
              "| nn.Conv1d (oneDNN) | 1.00 |",
              f"| stride-2 tap gathers + one GEMM per layer | {res['im2col_over_conv1d_time']:.2f} |", "",
              f"Largest output difference between the two: {diff:.1e}."]
    (HERE / "conv_profile.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
