"""How much did each shipped actor learn about each low-dimensional input? Its weights against their start.

    python experiments/train/input_weights.py [--policy METHOD=FILE ...]
        -> experiments/train/input_weights.json, input_weights.md

The actor's 128-unit layer takes the LiDAR features (256) and the six low-dimensional inputs of eq. 5
(goal x, y; neighbour x, y; velocity vx, wz; scaled by policies.network.LOW_SCALE). For each input's
column of that layer this reports its norm in the shipped actor, its norm at the start of training
(the trainer's first network: `ActorCritic` built after `torch.manual_seed(seed)` with the run's seed,
as `Trainer` builds it; CRL's stage-2 network is stage 1's expanded, so its start is not this one and
its rows say "–"), how far it moved (|W - W0|) and the cosine between W and W0. PPO-NC's neighbour input
is always zero (no communication), so its columns never get a gradient: they must read exactly W0,
which checks the reconstruction. A column that moved little compared with the others carries what
the untrained network put there, not what training taught.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import torch

from cacda_bench.policies.learned import LearnedPolicy
from cacda_bench.policies.network import ActorCritic

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
INPUTS = ("goal x", "goal y", "neighbour x", "neighbour y", "velocity vx", "velocity wz")


def _shipped() -> list[tuple[str, Path]]:
    runs = json.loads((HERE / "shipped.json").read_text())
    return [(m, HERE / r / "selected.pt") for m, r in runs.items()]


def _seed(path: Path) -> int | None:
    cfg = path.parent / "config.json"
    return int(json.loads(cfg.read_text())["seed"]) if cfg.is_file() else None


def measure(method: str, path: Path) -> dict:
    torch.set_num_threads(1)
    w = LearnedPolicy(method, path).model.actor.fc.weight.detach()
    low = w[:, -len(INPUTS):]
    seed = _seed(path)
    w0 = None
    if seed is not None and method != "cacda-crl":
        torch.manual_seed(seed)
        w0 = ActorCritic(lidar=True).actor.fc.weight.detach()[:, -len(INPUTS):]
    cols = {}
    for k, name in enumerate(INPUTS):
        c = {"norm": round(float(low[:, k].norm()), 3)}
        if w0 is not None:
            c |= {"norm0": round(float(w0[:, k].norm()), 3),
                  "moved": round(float((low[:, k] - w0[:, k]).norm()), 3),
                  "cos": round(float(torch.nn.functional.cosine_similarity(low[:, k], w0[:, k], dim=0)), 3)}
        cols[name] = c
    return {"method": method, "path": str(path.resolve().relative_to(ROOT)), "seed": seed,
            "lidar_column_norm_median": round(float(w[:, :-len(INPUTS)].norm(dim=0).median()), 3),
            "columns": cols}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--policy", nargs="+", default=None, metavar="METHOD=FILE",
                    help="actors to measure (default: the shipped ones, shipped.json)")
    args = ap.parse_args(argv)
    todo = _shipped()
    if args.policy:
        todo = []
        for s in args.policy:
            m, sep, f = s.partition("=")
            if not sep or not Path(f).is_file():
                ap.error(f"--policy {s!r}: give METHOD=FILE with an existing file")
            todo.append((m, Path(f)))
    res = [measure(m, p) for m, p in todo]
    (HERE / "input_weights.json").write_text(json.dumps(res, indent=1) + "\n")
    cmd = "python experiments/train/input_weights.py"
    if args.policy:
        cmd += " --policy " + " ".join(args.policy)
    lines = ["# What each actor's first layer learned per low-dimensional input", "", f"`{cmd}`", "",
             "Per input column of the actor's 128-unit layer (inputs scaled by LOW_SCALE): norm now; for "
             "runs whose start network is rebuilt from their seed, its norm at the start, |W - W0| and "
             "cos(W, W0).",
             "", "| actor | " + " | ".join(INPUTS) + " | LiDAR columns (median norm) |",
             "|---|" + "---|" * (len(INPUTS) + 1)]
    for r in res:
        cells = []
        for name in INPUTS:
            c = r["columns"][name]
            more = (f" (from {c['norm0']:.2f}; moved {c['moved']:.2f}, cos {c['cos']:.2f})"
                    if "moved" in c else " (–)")
            cells.append(f"{c['norm']:.2f}{more}")
        lines.append(f"| {r['method']} `{r['path']}` | " + " | ".join(cells)
                     + f" | {r['lidar_column_norm_median']:.2f} |")
    (HERE / "input_weights.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
