"""Which 2-D trainer model predicts the bench? Collisions of the same policy in each.

    python experiments/transfer_gap/trainer_models.py [--episodes 8] [--jitter 0.1] [--scene stage2]
                                                      [--policy METHOD=FILE ...]
        -> experiments/transfer_gap/trainer_models.json, trainer_models.md

Each learned method's policy flies --episodes mean-action episodes of the training scene (the first
from Table 3's starts, the others from starts moved by N(0, --jitter) m; collisions terminal, as
the policies trained) in three models of train/sim2d.py: the unicycle with every other UAV always
seen (`unicycle`/`full`, how every run before 2026-12-16 trained), the world-frame velocity lag
(`world_lag`/`full`, experiments/transfer_lag/turn.md), and that with the planar ring's
visibility of other UAVs (`world_lag`/`ring`, cacda_bench/train/measured/visibility.json). Beside
them the bench's share of collided UAVs with a primary first event (the like-for-like number)
from cascade.json, when cascade.py flew the same policy file (sha256); otherwise "–".
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from cascade import trainer_rates

from cacda_bench.policies.learned import METHODS, policy_arg, shipped_policies

HERE = Path(__file__).resolve().parent
MODELS = (("unicycle", "full"), ("world_lag", "full"), ("world_lag", "ring"))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default="stage2")
    ap.add_argument("--episodes", type=int, default=8)
    ap.add_argument("--jitter", type=float, default=0.1)
    ap.add_argument("--policy", nargs="*", default=[], type=policy_arg, metavar="METHOD=FILE")
    ap.add_argument("--methods", nargs="+", default=list(METHODS), choices=METHODS)
    args = ap.parse_args(argv)
    if args.episodes < 1:
        ap.error(f"--episodes must be >= 1, got {args.episodes}")
    files: dict[str, Path] = dict(args.policy)
    torch.set_num_threads(1)
    cascade = {}
    if (HERE / "cascade.json").is_file():
        c = json.loads((HERE / "cascade.json").read_text())
        if c.get("scene") == args.scene:
            cascade = c["results"]
    res: dict[str, dict] = {}
    for m, pol in shipped_policies(args.methods, files, log=lambda msg: print(msg, file=sys.stderr)).items():
        r: dict = {"policy": pol.info}
        for motion, vis in MODELS:
            t = trainer_rates(pol, args.scene, True, motion, args.episodes, args.jitter, vis)
            r[f"{motion}/{vis}"] = {"collided": float(np.mean(t["collided"])),
                                    "arrived_clean": float(np.mean(t["arrived_clean"])),
                                    "closest_uav_median": float(np.median(t["closest_uav"]))}
        b = cascade.get(m)
        same = b is not None and b["policy"]["sha256"] == pol.info["sha256"]
        r["bench"] = ({"primary": b["bench"]["primary"], "collided": b["bench"]["collided"],
                       "arrived_clean": b["bench"]["arrived_clean"],
                       "trials": len(b["bench_trials"])} if same else None)
        res[m] = r
        print(m, json.dumps({k: v for k, v in r.items() if k != "policy"}), flush=True)
    cmd = "python experiments/transfer_gap/trainer_models.py " + " ".join(
        argv if argv is not None else sys.argv[1:])
    (HERE / "trainer_models.json").write_text(json.dumps({"command": cmd.strip(), "scene": args.scene,
                                                          "results": res}, indent=2) + "\n")

    def pct(x: float | None) -> str:
        return "–" if x is None else f"{100 * x:.0f} %"

    head = " | ".join(f"trainer `{mo}`/`{v}`" for mo, v in MODELS)
    lines = [f"# Collisions of the same policy in the trainer's models and on the bench (`{args.scene}`)", "",
             f"`{cmd.strip()}`. Mean action, collisions terminal; trainer: {args.episodes} episodes per "
             f"model (the first from Table 3's starts, the others moved by N(0, {args.jitter:g} m)); "
             "bench: cascade.json's seeded trials (primary first events), where it flew the same file. "
             "Shares of UAVs that collided; arrived without a collision in brackets.", "",
             f"| method | {head} | bench (primary) |", "|---|" + "---|" * (len(MODELS) + 1)]
    for m, r in res.items():
        cells = [f"{pct(r[f'{mo}/{v}']['collided'])} ({pct(r[f'{mo}/{v}']['arrived_clean'])})"
                 for mo, v in MODELS]
        b = r["bench"]
        bench = "–" if b is None else f"{pct(b['primary'])} ({pct(b['arrived_clean'])}; {b['trials']} trials)"
        lines.append(f"| {m} | " + " | ".join(cells) + f" | {bench} |")
    lines += ["", "Policies: " + "; ".join(
        f"{m} `{Path(r['policy']['path']).name}` sha256 {r['policy']['sha256'][:12]}, trained in "
        f"{r['policy']['motion']}/{r['policy']['visibility']}, selected at "
        f"{r['policy']['selected']['samples']:,} samples" for m, r in res.items())]
    (HERE / "trainer_models.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
