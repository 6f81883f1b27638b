"""A run's actor averaged over its last snapshots (weight averaging, as SWA does for a training tail).

Consecutive stage-2 snapshots of one run score alike on the training scenes yet fly far apart on the bench
(experiments/table5/spread/): each is one point of a noisy walk. The mean of a run's last N snapshots'
weights (Izmailov et al. 2018, "Averaging weights leads to wider optima and better generalization";
Nikishin et al. 2018 for RL) is one actor in the middle of that walk. This writes it as a policy file that
the bench and `train.select` read like any other: the last snapshot's record (stage, models, samples:
the average uses no training beyond it) with the averaged actor and `averaged` naming the iterations.
Only the actor is averaged (the critic is not flown).

    python experiments/train/average.py experiments/train/cacda-crl-lrv3 --last 20 --out FILE
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

import torch

from cacda_bench.errors import UserInputError
from cacda_bench.policies.files import read_checkpoint, write_compressed
from cacda_bench.train.trainer import SNAPSHOTS


def average(run: Path, last: int) -> dict[str, Any]:
    """The record of the run's last snapshot with the mean actor of its `last` snapshots."""
    snaps = sorted((run / SNAPSHOTS).glob("iter*.pt"))
    if last < 2:
        raise UserInputError(f"--last {last}: an average needs at least 2 snapshots")
    if len(snaps) < last:
        raise UserInputError(f"--last {last}: {run / SNAPSHOTS} holds {len(snaps)} snapshots "
                             "(snapshots are not committed: the run's own machine has them)")
    cks = [read_checkpoint(p) for p in snaps[-last:]]
    head = cks[-1]
    for p, ck in zip(snaps[-last:], cks, strict=True):
        if ck.get("method") != head.get("method") or ck.get("network") != head.get("network"):
            raise UserInputError(f"--last {last}: {p.name} holds a {ck.get('method')} {ck.get('network')} "
                                 f"actor, {snaps[-1].name} a {head.get('method')} {head.get('network')} one")
        if {k: v.shape for k, v in ck["actor"].items()} != {k: v.shape for k, v in head["actor"].items()}:
            raise UserInputError(f"--last {last}: {p.name}'s actor is shaped unlike {snaps[-1].name}'s")
    actor = {k: torch.stack([ck["actor"][k].double() for ck in cks]).mean(0).to(v.dtype)
             for k, v in head["actor"].items()}
    iterations = [int(ck["iteration"]) for ck in cks]
    return head | {"actor": actor, "averaged": {"iterations": iterations,
                                                "samples": [int(ck["samples"]) for ck in cks]},
                   "selected": {"iteration": iterations[-1], "samples": int(head["samples"]),
                                "averaged_from": iterations[0]}}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python experiments/train/average.py", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", type=Path)
    ap.add_argument("--last", type=int, required=True, metavar="N")
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args(argv)
    try:
        if not (args.run / SNAPSHOTS).is_dir():
            raise UserInputError(f"{args.run}: no {SNAPSHOTS}/ folder (not a training run with --snapshots)")
        ck = average(args.run, args.last)
    except UserInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    args.out.parent.mkdir(parents=True, exist_ok=True)
    write_compressed(ck, args.out)
    its = ck["averaged"]["iterations"]
    print(f"{args.out}: the mean actor of {args.run.name}'s snapshots {its[0]}-{its[-1]} ({len(its)})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
