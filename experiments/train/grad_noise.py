"""How much of one update's policy gradient is signal: independent batches from one frozen actor.

Every stage since 2026-12-16 moves the actor by about Table 2's KL_target per iteration, so what a
step is worth depends on how well one batch's gradient points. This resumes a copy of a run's
checkpoint (the run itself is not touched) with the run's own trainer options, collects `--batches`
successive batches of the stage's T_max samples with the actor frozen (no update between them), and
takes each batch's policy gradient at the current actor, as line 12 of Algorithm 1 starts from it:
the gradient of mean(Â · log π(a|s)) over the batch, Â normalised over the batch as the update does.
Two independent estimates g₁, g₂ of a gradient g with per-batch noise of variance s²/n have
E[cos(g₁, g₂)] ≈ ρ = |g|² / (|g|² + s²/n), the share of signal; averaging k batches gives
ρ_k = kρ / (1 + (k − 1)ρ). Reported: the median cosine of every pair of single batches, and of
every pair of disjoint means of `--group` batches (the gradient of a batch `--group` times as big), beside
ρ_k predicted from the single batches'; and McCandlish et al.'s (2018) simple noise scale
B = tr(Σ)/|g|² (per-sample covariance Σ), from the unbiased |g|² ≈ mean of g_i·g_j over pairs i ≠ j and
tr(Σ)/n ≈ mean |g_i|² − |g|²: the batch at which a step's noise equals its signal (ρ = 1/2). Successive
batches share the environments' episodes at their seams, so they are nearly, not exactly, independent.

    python experiments/train/grad_noise.py experiments/train/cacda-crl-sigma --name crl-sigma \\
        -- cacda-crl --stage1-scale 0.33 1.0 --motion world_lag --visibility ring ...   (the run's options)
    -> experiments/train/grad_noise_NAME.json and .md (or --out DIR); --sigma S samples the batches
    with another exploration noise than the stage's (the actor's mean unchanged), --lam L computes
    their advantages with another GAE lambda (the same samples)
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import statistics
import sys
from pathlib import Path

import numpy as np
import torch

from cacda_bench.errors import UserInputError
from cacda_bench.policies.network import ActorCritic
from cacda_bench.train.ppo import Batch, normalized_advantages
from cacda_bench.train.probe import resumed_copy
from cacda_bench.train.trainer import check_lam, check_sigma

HERE = Path(__file__).resolve().parent


def batch_gradient(model: ActorCritic, batch: Batch) -> np.ndarray:
    """The batch's policy gradient at `model`'s actor (flattened, float64)."""
    adv = normalized_advantages(batch)
    params = [p for p in model.actor.parameters() if p.requires_grad]
    total = [torch.zeros_like(p) for p in params]
    n = len(batch)
    for i in range(0, n, 2048):  # the batch's mean, in chunks (memory)
        idx = torch.arange(i, min(i + 2048, n))
        mean = model.mean(*batch.take(idx))
        loss = (adv[idx] * model.log_prob(mean, batch.action[idx])).sum() / n
        for acc, g in zip(total, torch.autograd.grad(loss, params), strict=True):
            acc += g
    return torch.cat([g.flatten() for g in total]).double().numpy()


def signal_noise(gram: np.ndarray) -> tuple[float, float]:
    """From the Gram matrix of independent batch gradients: the unbiased |g|² (mean off-diagonal
    product) and the per-batch noise tr(Σ)/n (mean squared norm minus that)."""
    m = len(gram)
    signal = float((gram.sum() - np.trace(gram)) / (m * (m - 1)))
    return signal, float(np.trace(gram) / m) - signal


def cosines(vs: list[np.ndarray]) -> list[float]:
    return [float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b))) for a, b in itertools.combinations(vs, 2)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", type=Path)
    ap.add_argument("--name", required=True)
    ap.add_argument("--batches", type=int, default=16)
    ap.add_argument("--group", type=int, default=4)
    ap.add_argument("--sigma", type=float, default=None,
                    help="sample and score the batches with this exploration noise instead of the stage's")
    ap.add_argument("--lam", type=float, default=None,
                    help="compute the batches' advantages with this GAE lambda instead of the run's")
    ap.add_argument("--out", type=Path, default=HERE, help="results folder (default: beside this file)")
    argv = sys.argv[1:] if argv is None else argv
    cut = argv.index("--") if "--" in argv else len(argv)
    args, rest = ap.parse_args(argv[:cut]), argv[cut + 1:]  # after "--": the run's trainer options
    try:
        if args.batches < 2 * args.group or args.group < 1:
            raise UserInputError(f"--batches {args.batches} --group {args.group}: expected at least two "
                                 "groups of at least one batch")
        with resumed_copy(args.run, rest) as (t, ck):
            st = t.stages[t.stage_idx]
            if args.sigma is not None:
                check_sigma(args.sigma, "--sigma")
                t.model.sigma = args.sigma
            if args.lam is not None:
                check_lam(args.lam, "--lam")
                st = t.stages[t.stage_idx] = dataclasses.replace(st, lam=args.lam)
            grads = []
            for k in range(args.batches):
                grads.append(batch_gradient(t.model, t.rollout()[0]))
                print(f"batch {k + 1}/{args.batches}: |g| {np.linalg.norm(grads[-1]):.4g}", flush=True)
    except UserInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    single = cosines(grads)
    groups = [np.mean(grads[i:i + args.group], axis=0) for i in range(0, args.batches - args.group + 1,
                                                                      args.group)]
    grouped = cosines(groups)
    rho = statistics.median(single)
    n = st.t_max
    gram = np.array([[float(a @ b) for b in grads] for a in grads])
    signal, noise = signal_noise(gram)
    scale = n * noise / signal if signal > 0 else float("inf")
    # leave-one-batch-out jackknife of the |g|² estimate
    m = len(grads)
    loo = [signal_noise(np.delete(np.delete(gram, i, 0), i, 1))[0] for i in range(m)]
    signal_se = float(np.sqrt((m - 1) / m * np.sum((np.array(loo) - np.mean(loo)) ** 2)))
    k = args.group
    result = {
        "run": str(args.run), "stage": st.name, "iteration": int(ck["iteration"]),
        "samples": int(ck["samples"]),
        "t_max": st.t_max, "sigma": t.model.sigma, "stage_sigma": st.sigma,
        "lam": st.lam, "batches": args.batches,
        "group": k, "trainer_options": rest,
        "single": {"pairs": len(single), "median_cos": rho, "mean_cos": statistics.fmean(single),
                   "min": min(single), "max": max(single), "cos": single},
        "grouped": {"pairs": len(grouped), "median_cos": statistics.median(grouped),
                    "mean_cos": statistics.fmean(grouped), "cos": grouped},
        "predicted_grouped_cos": k * rho / (1 + (k - 1) * rho),
        "grad_norm_median": statistics.median(float(np.linalg.norm(g)) for g in grads),
        "signal_sq_norm": signal, "signal_sq_norm_jackknife_se": signal_se, "noise_per_batch": noise,
        "noise_scale_samples": scale, "gram": gram.tolist(),
    }
    out = args.out / f"grad_noise_{args.name}"  # NAME may hold dots: no with_suffix
    Path(f"{out}.json").write_text(json.dumps(result, indent=1) + "\n")
    md = [f"# Policy-gradient agreement between independent batches: {args.run.name}", "",
          f"`python experiments/train/grad_noise.py {args.run} --name {args.name} --batches {args.batches} "
          f"--group {k}{'' if args.sigma is None else f' --sigma {args.sigma:g}'}"
          f"{'' if args.lam is None else f' --lam {args.lam:g}'} -- {' '.join(rest)}`", "",
          f"Actor of iteration {result['iteration']} ({result['samples']:,} samples, stage `{st.name}`), "
          f"frozen; {args.batches} successive batches of T_max {st.t_max} samples, sampled with σ "
          f"{t.model.sigma:g} (the stage's: {st.sigma:g}), advantages with GAE λ {st.lam:g}.", "",
          "| gradient from | pairs | median cos | mean cos | range |", "|---|---|---|---|---|",
          f"| one batch ({st.t_max} samples) | {len(single)} | {rho:.3f} | "
          f"{result['single']['mean_cos']:.3f} | {min(single):.3f} .. {max(single):.3f} |",
          f"| mean of {k} batches ({k * st.t_max} samples) | {len(grouped)} | "
          f"{result['grouped']['median_cos']:.3f} | {result['grouped']['mean_cos']:.3f} | "
          f"{min(grouped):.3f} .. {max(grouped):.3f} |", "",
          f"Predicted for {k} batches from one batch's median, kρ/(1 + (k − 1)ρ): "
          f"{result['predicted_grouped_cos']:.3f}.", "",
          f"|g|² (mean of g_i·g_j, i ≠ j): {signal:.4g} ± {signal_se:.2g} (jackknife SE over batches); "
          f"noise per batch tr(Σ)/n: {noise:.4g}; "
          + (f"noise scale B = tr(Σ)/|g|²: {scale:,.0f} samples ({scale / n:.0f} batches of {n})."
             if signal > 0 else "noise scale B: unbounded (no signal measured above the noise)."), ""]
    Path(f"{out}.md").write_text("\n".join(md) + "\n")
    print("\n".join(md))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
