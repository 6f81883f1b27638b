"""What the actor's Adam moments carried from the previous update do to the next one.

Resumes a copy of a run's checkpoint (the run itself is not touched) with the run's own trainer
options, collects the batch the run would collect next, and runs Algorithm 1's actor update on it
from the same weights under each rule of `--rules`: with the optimizer's moments as the run carried
them ("carry", learner versions 1-2), with only the first moment zeroed ("zero-m", a diagnosis: the
carried scale alone), with fresh moments ("fresh", version 3), and with fresh moments and the step
growing linearly to lr_θ over the first epoch ("warmup", version 4). With `--batches K` it does so on
the K batches the run would collect next from these weights. Reported for each: the full-batch
KL/KL_target after the first step alone, the update's steps, its largest minibatch KL/KL_target, where
it stopped and β before and after.

    python experiments/retrain/first_step.py runs/retrain-v2/cacda-drl --name drl-v2 \\
        -- cacda-drl --actor-moments carry ...      (the run's trainer options, as in run.sh)
    -> experiments/retrain/first_step_NAME.json and .md
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import sys
from pathlib import Path

import torch

from cacda_bench.errors import UserInputError
from cacda_bench.policies.network import ActorCritic
from cacda_bench.train.ppo import Batch, Learner, normalized_advantages, update
from cacda_bench.train.probe import resumed_copy
from cacda_bench.train.trainer import Trainer

HERE = Path(__file__).resolve().parent
RULES = ("carry", "zero-m", "fresh", "warmup")


def _optimizer(t: Trainer, model: ActorCritic, rule: str) -> torch.optim.Adam:
    opt = torch.optim.Adam(model.actor.parameters(), lr=t.cfg.ppo.lr_pi)
    if rule in ("carry", "zero-m"):
        opt.load_state_dict(t.opt_pi.state_dict())
    if rule == "zero-m":
        for s in opt.state.values():
            s["exp_avg"].zero_()
    return opt


def _full_kl(model: ActorCritic, batch: Batch, learner: Learner) -> float:
    with torch.no_grad():
        n, total = len(batch), 0.0
        for i in range(0, n, 1024):
            idx = torch.arange(i, min(n, i + 1024))
            total += float(learner.kl(model, batch.mean_old[idx], model.mean(*batch.take(idx))).sum())
        return total / n


def first_step_kl(t: Trainer, batch: Batch, rule: str) -> float:
    """The full-batch KL after one actor step on the first 1024 samples of a permutation (seed 0)."""
    model = copy.deepcopy(t.model)
    opt = _optimizer(t, model, rule)
    learner = t.cfg.learner
    idx = torch.randperm(len(batch), generator=torch.Generator().manual_seed(0))[:t.cfg.ppo.minibatch]
    adv = normalized_advantages(batch)[idx]
    logp = learner.log_prob(model, model.mean(*batch.take(idx)), batch.action[idx])
    logp_old = learner.log_prob(model, batch.mean_old[idx], batch.action[idx]).detach()
    opt.zero_grad()
    (-(torch.exp(logp - logp_old) * adv).mean()).backward()
    if rule == "warmup":  # the first of one epoch's warm-up steps
        for g in opt.param_groups:
            g["lr"] /= -(-len(batch) // t.cfg.ppo.minibatch)
    opt.step()
    return _full_kl(model, batch, learner)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", type=Path)
    ap.add_argument("--name", required=True)
    ap.add_argument("--out", type=Path, default=HERE, help="results folder (default: beside this file)")
    ap.add_argument("--rules", nargs="+", choices=RULES, default=list(RULES))
    ap.add_argument("--batches", type=int, default=1, help="the next K batches, each from the same weights")
    argv = sys.argv[1:] if argv is None else argv
    cut = argv.index("--") if "--" in argv else len(argv)
    args, rest = ap.parse_args(argv[:cut]), argv[cut + 1:]
    if args.batches < 1:
        ap.error(f"--batches {args.batches}: at least 1")
    torch.set_num_threads(1)
    try:
        with resumed_copy(args.run, rest) as (t, ck):
            target = t.cfg.ppo.kl_target
            rows = []
            for b in range(args.batches):
                batch = t.rollout()[0]
                for rule in args.rules:
                    model = copy.deepcopy(t.model)
                    opt_v = torch.optim.Adam(model.critic.parameters(), lr=t.stages[t.stage_idx].lr_v)
                    opt_v.load_state_dict(t.opt_v.state_dict())
                    # "zero-m" and "carry" keep the optimizer's state: the update must not clear it
                    moments = rule if rule in ("fresh", "warmup") else "carry"
                    learner = dataclasses.replace(t.cfg.learner, actor_moments=moments)
                    st = update(model, _optimizer(t, model, rule), opt_v, batch, t.beta, t.cfg.ppo,
                                torch.Generator().manual_seed(0), t.cfg.device, learner)
                    rows.append({"batch": b, "rule": rule,
                                 "first_step_kl_ratio": first_step_kl(t, batch, rule) / target,
                                 "pi_steps": int(st["pi_steps"]), "kl_max_ratio": st["kl_max_ratio"],
                                 "kl_ratio": st["kl"] / target, "stopped": bool(st["kl_stopped"]),
                                 "beta_before": t.beta, "beta_after": st["beta"]})
                    print(rows[-1], flush=True)
    except UserInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    result = {"run": str(args.run), "iteration": int(ck["iteration"]), "samples": int(ck["samples"]),
              "stage": t.stages[t.stage_idx].name, "batch": len(batch), "batches": args.batches,
              "trainer_options": rest,
              "rules": rows}
    out = args.out / f"first_step_{args.name}"
    Path(f"{out}.json").write_text(json.dumps(result, indent=1) + "\n")
    md = [f"# The actor's Adam moments and the next updates: {args.run.name}", "",
          f"`python experiments/retrain/first_step.py {args.run} --name {args.name} "
          f"--rules {' '.join(args.rules)} --batches {args.batches} -- {' '.join(rest)}`", "",
          f"Checkpoint of iteration {result['iteration']} ({result['samples']:,} samples, stage "
          f"`{result['stage']}`); {args.batches} batch(es) of about {len(batch)} samples, one update "
          "from the same weights per batch and rule.", "",
          "| batch | moments | KL/KL_t after the first step (full batch) | steps | max minibatch KL/KL_t "
          "| stopped | β before → after |", "|---|---|---|---|---|---|---|"]
    md += [f"| {r['batch']} | {r['rule']} | {r['first_step_kl_ratio']:.2f} | {r['pi_steps']} | "
           f"{r['kl_max_ratio']:.2f} | "
           f"{'yes' if r['stopped'] else 'no'} | {r['beta_before']:.3g} → {r['beta_after']:.3g} |"
           for r in rows]
    Path(f"{out}.md").write_text("\n".join(md) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
