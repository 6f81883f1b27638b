"""How well the critic predicts the returns of the next batch, under Table 2's fit and under others.

GAE's advantages lean on the critic's values; a critic that explains little of its returns gives the
policy gradient little but noise (grad_noise.py). The trainer logs the explained variance of each
batch's reward-to-go by the critic that made its advantages (metrics.jsonl: v_explained_variance); this
asks what the critic's fit does to it, with the actor out of the picture. It resumes a copy of a run's
checkpoint (the run itself is not touched) with the run's own trainer options, collects `--batches`
successive batches with the actor frozen, and then, for each fit LR:EPOCHS of `--fits`, goes through the
batches in order with a copy of the run's critic and its Adam moments (only the step size set to LR):
the explained variance of batch k by the critic fitted on batches 0..k−1 (out of sample, what the
advantages get), then EPOCHS epochs of Algorithm 1's critic loss on batch k (minibatches of Table 2's
setting), then its explained variance of batch k again (in sample). Every fit sees the same batches, whose
reward-to-go is bootstrapped with the run's critic at time caps and batch ends, as the run's was.

    python experiments/train/critic_fit.py experiments/train/cacda-drl-lam --name drl-lam \\
        -- cacda-drl --motion world_lag --visibility ring ...   (the run's options)
    -> experiments/train/critic_fit_NAME.json and .md (or --out DIR)
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import statistics
import sys
from pathlib import Path

import torch

from cacda_bench.errors import UserInputError
from cacda_bench.policies.network import ActorCritic
from cacda_bench.train.ppo import Batch, explained_variance, fit_critic
from cacda_bench.train.probe import resumed_copy

HERE = Path(__file__).resolve().parent
TABLE2 = "1e-3:10"  # lr_phi and E_v of Table 2


@torch.no_grad()
def values(model: ActorCritic, batch: Batch) -> torch.Tensor:
    n = len(batch)
    return torch.cat([model.value(*batch.take(torch.arange(i, min(i + 4096, n)))) for i in range(0, n, 4096)])


def parse_fit(text: str) -> tuple[float, int]:
    """LR:EPOCHS, e.g. 1e-3:10."""
    try:
        lr_s, ep_s = text.split(":")
        lr, epochs = float(lr_s), int(ep_s)
    except ValueError:
        raise UserInputError(f"--fits {text}: expected LR:EPOCHS, e.g. {TABLE2}") from None
    if not (math.isfinite(lr) and lr > 0.0 and epochs >= 0):  # as trainer.check_lr: also NaN and inf
        raise UserInputError(f"--fits {text}: expected a step size LR > 0 and EPOCHS >= 0")
    return lr, epochs


def score(model: ActorCritic, opt_state: dict, batches: list[Batch], lr: float, epochs: int,
          minibatch: int, seed: int) -> list[dict[str, float]]:
    """Per batch, in order: out-of-sample and in-sample explained variance, first and last epoch loss."""
    m = copy.deepcopy(model)
    opt = torch.optim.Adam(m.critic.parameters(), lr=lr)
    opt.load_state_dict(copy.deepcopy(opt_state))
    for g in opt.param_groups:
        g["lr"] = lr
    gen = torch.Generator().manual_seed(seed)  # the same minibatch order for every fit
    rows = []
    for b in batches:
        before = explained_variance(values(m, b), b.ret)
        first, last = fit_critic(m, opt, b, epochs, minibatch, gen)
        rows.append({"ev_out": before, "ev_in": explained_variance(values(m, b), b.ret),
                     "loss_first_epoch": first, "loss_last_epoch": last, "ret_var": float(b.ret.var())})
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", type=Path)
    ap.add_argument("--name", required=True)
    ap.add_argument("--batches", type=int, default=10)
    ap.add_argument("--fits", nargs="+", default=[TABLE2, "3e-4:10", "1e-4:10", "1e-3:3"],
                    help=f"LR:EPOCHS of the critic's fit per batch (default: Table 2's {TABLE2} and others)")
    ap.add_argument("--out", type=Path, default=HERE, help="results folder (default: beside this file)")
    argv = sys.argv[1:] if argv is None else argv
    cut = argv.index("--") if "--" in argv else len(argv)
    args, rest = ap.parse_args(argv[:cut]), argv[cut + 1:]  # after "--": the run's trainer options
    try:
        if args.batches < 2:
            raise UserInputError(f"--batches {args.batches}: expected at least 2 (the first is "
                                 "scored with the run's own critic only)")
        fits = [parse_fit(f) for f in args.fits]
        with resumed_copy(args.run, rest) as (t, ck):
            st = t.stages[t.stage_idx]
            batches = []
            for k in range(args.batches):
                batches.append(t.rollout()[0])
                print(f"batch {k + 1}/{args.batches}: {len(batches[-1])} samples", flush=True)
            results = []
            for text, (lr, epochs) in zip(args.fits, fits, strict=True):
                rows = score(t.model, t.opt_v.state_dict(), batches, lr, epochs, t.cfg.ppo.minibatch,
                             t.cfg.seed)
                out_of_sample = [r["ev_out"] for r in rows[1:]]  # batch 0: the run's own critic, for all
                half = out_of_sample[len(out_of_sample) // 2:]
                results.append({"fit": text, "lr": lr, "epochs": epochs, "batches": rows,
                                "ev_out_median": statistics.median(out_of_sample),
                                "ev_out_last_half_median": statistics.median(half),
                                "ev_in_median": statistics.median(r["ev_in"] for r in rows)})
                print(f"{text}: out of sample {results[-1]['ev_out_median']:.3f}, in sample "
                      f"{results[-1]['ev_in_median']:.3f}", flush=True)
    except UserInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    first_ev = results[0]["batches"][0]["ev_out"]
    result = {"run": str(args.run), "stage": st.name, "iteration": int(ck["iteration"]),
              "samples": int(ck["samples"]), "t_max": st.t_max, "batches": args.batches,
              "minibatch": t.cfg.ppo.minibatch, "trainer_options": rest,
              "run_critic_ev_first_batch": first_ev, "fits": results}
    out = args.out / f"critic_fit_{args.name}"  # NAME may hold dots: no with_suffix
    Path(f"{out}.json").write_text(json.dumps(result, indent=1) + "\n")
    md = [f"# The critic's explained variance of the next batch's returns: {args.run.name}", "",
          f"`python experiments/train/critic_fit.py {args.run} --name {args.name} --batches {args.batches} "
          f"--fits {' '.join(args.fits)} -- {' '.join(rest)}`", "",
          f"Actor of iteration {result['iteration']} ({result['samples']:,} samples, stage `{st.name}`), "
          f"frozen; {args.batches} successive batches of T_max {st.t_max} samples. The run's critic explains "
          f"{first_ev:.3f} of the first batch's reward-to-go variance (median variance "
          f"{statistics.median(float(b.ret.var()) for b in batches):.2f}).", "",
          "| fit per batch (Adam step : epochs) | explained variance of the next batch, median "
          "(batches 2..) | same, last half | in sample after the fit, median |", "|---|---|---|---|"]
    for r in results:
        tag = " (Table 2)" if r["fit"] == TABLE2 else ""
        md.append(f"| {r['fit']}{tag} | {r['ev_out_median']:.3f} | {r['ev_out_last_half_median']:.3f} | "
                  f"{r['ev_in_median']:.3f} |")
    md.append("")
    Path(f"{out}.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
