"""`python -m cacda_bench.train {cacda-crl,cacda-drl,ppo-nc} [--budget N] [--out DIR] [--resume]`

Trains one method with the paper's PPO (Algorithm 1) in the 2-D simulator; the budget counts
agent-steps (samples) over all stages. Writes DIR/config.json, DIR/metrics.jsonl (one row per
iteration), DIR/checkpoint.pt (atomic, every --checkpoint-minutes and at the end or on
Ctrl-C/SIGTERM), DIR/policy.pt (the final actor) and DIR/curve.png.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING

from cacda_bench.errors import UserInputError
from cacda_bench.train.settings import add_arguments, from_args

if TYPE_CHECKING:
    from cacda_bench.train.trainer import TrainConfig


def parser() -> argparse.ArgumentParser:
    """The trainer's command line (also parsed by tools that rebuild a run's configuration)."""
    ap = argparse.ArgumentParser(prog="python -m cacda_bench.train", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("method", choices=("cacda-crl", "cacda-drl", "ppo-nc"))
    ap.add_argument("--budget", type=int, default=2_000_000, help="agent-steps over all stages")
    ap.add_argument("--out", type=Path, default=None, help="run folder (default runs/train/METHOD)")
    ap.add_argument("--resume", action="store_true", help="continue exactly from OUT/checkpoint.pt")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--envs", type=int, default=8, help="parallel environments of the scene's 12 UAVs")
    ap.add_argument("--threads", type=int, default=1, help="torch threads (fixed for exact resume)")
    ap.add_argument("--device", default="cpu", help="cpu (default) or cuda")
    ap.add_argument("--backend", choices=("local", "ray"), default="local",
                    help="ray: rollout workers as Ray actors (local machine or --address)")
    ap.add_argument("--ray-workers", type=int, default=2)
    ap.add_argument("--address", default=None, help="an existing Ray cluster")
    ap.add_argument("--checkpoint-minutes", type=float, default=5.0)
    ap.add_argument("--checkpoint-every-iter", type=int, default=0)
    ap.add_argument("--stop-at-iteration", type=int, default=None, metavar="N",
                    help="stop after iteration N with a checkpoint, before the budget (to branch a run at "
                         "an iteration: copy the folder, resume the copy with other settings)")
    ap.add_argument("--carry-optimizer", action="store_true",
                    help="with --resume and another setting: the new stage goes on with the stage before's "
                         "KL coefficient beta and Adam moments instead of Table 2's beta0 and fresh moments, "
                         "whose first updates overshoot KL_target (ours; recorded in the stage)")
    ap.add_argument("--precision", choices=("auto", "bf16", "fp32"), default="auto",
                    help="the update's passes; auto: bfloat16 where the device has it natively (CUDA, "
                         "AVX512-BF16/AMX CPUs), else float32, and with --resume the run's recorded "
                         "precision, so that a resume on another machine stays exact")
    ap.add_argument("--collisions-continue", action="store_true",
                    help="a collision is penalized but does not end the UAV's episode (as on the bench)")
    ap.add_argument("--stage1-scale", type=float, nargs=2, default=(1.0, 1.0), metavar=("LO", "HI"),
                    help="cacda-crl: fly stage 1's crossing scaled by U(LO, HI) at every reset (ours; "
                         "default 1 1, Table 3's fixed scene, as the paper)")
    add_arguments(ap)  # the stage settings (train/settings.py): each a flag
    ap.add_argument("--likelihood", choices=("censored", "gaussian"), default="censored",
                    help="the learner's likelihood (train/ppo.py Learner): censored, of the action the "
                         "simulator executed, the sample clipped to eq. 6's box (default); gaussian, of the "
                         "unclipped sample (learner version 1's rule). Fixed for a run")
    ap.add_argument("--kl-check", choices=("minibatch", "epoch"), default="minibatch",
                    help="the learner's KL control: minibatch, stop before the first step beyond "
                         "4 KL_target with beta in [0.01, 100] (default); epoch, the epoch's mean KL after "
                         "the epoch, beta unbounded (learner version 1's rule). Fixed for a run")
    ap.add_argument("--fields", choices=("dense", "parked"), default="parked",
                    help="parked: a UAV that arrives or collides waits until its whole environment resets "
                         "(default, the learner probe's choice); dense: it flies again from its start once "
                         "that is 2 m clear. Fixed for a run")
    ap.add_argument("--actor-moments", choices=("warmup", "fresh", "carry"), default="warmup",
                    help="warmup: each update's actor steps start from zero Adam moments, the step growing "
                         "linearly to lr_θ over the first epoch (default, learner version 4); fresh: zero "
                         "moments at the full step (version 3); carry: the previous update's moments "
                         "(versions 1-2). Fixed for a run")
    ap.add_argument("--eval-every", type=int, default=5,
                    help="iterations between model-selection evaluations on the training scene (0: off)")
    ap.add_argument("--snapshots", action="store_true",
                    help="keep every evaluated LiDAR actor in OUT/snapshots (for cacda_bench.train.select)")
    ap.add_argument("--quiet", action="store_true")
    return ap


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    if args.budget <= 0:
        print(f"error: --budget must be > 0 samples, got {args.budget}", file=sys.stderr)
        return 2
    counts = (("--seed", args.seed, 0), ("--envs", args.envs, 1), ("--threads", args.threads, 1),
              ("--ray-workers", args.ray_workers, 1), ("--eval-every", args.eval_every, 0),
              ("--checkpoint-every-iter", args.checkpoint_every_iter, 0))
    for flag, value, least in counts:
        if value < least:
            print(f"error: {flag} {value}: expected an integer >= {least}", file=sys.stderr)
            return 2
    if args.address is not None and args.backend != "ray":
        print(f"error: --address {args.address}: a Ray cluster's address, for --backend ray only",
              file=sys.stderr)
        return 2
    if not args.checkpoint_minutes > 0:
        print(f"error: --checkpoint-minutes {args.checkpoint_minutes}: expected minutes > 0", file=sys.stderr)
        return 2
    out = args.out or Path("runs") / "train" / args.method
    missing = [d for d in (out, *out.parents) if not d.exists()]  # the folders a new run would make
    try:
        return _run(args, out)
    except UserInputError as exc:
        for d in missing:  # a refused run leaves no folder it made (the deepest first; only empty ones)
            with contextlib.suppress(OSError):
                d.rmdir()
        print(f"error: {exc}", file=sys.stderr)
        return 2


def train_config(args: argparse.Namespace) -> TrainConfig:
    """The run's configuration from parsed command-line arguments."""
    from cacda_bench.train.ppo import Learner, PPOConfig, fast_bf16
    from cacda_bench.train.trainer import TrainConfig

    return TrainConfig(method=args.method, budget=args.budget, seed=args.seed, n_envs=args.envs,
                       threads=args.threads, device=args.device,
                       checkpoint_every_s=60.0 * args.checkpoint_minutes,
                       checkpoint_every_iter=args.checkpoint_every_iter, backend=args.backend,
                       ray_workers=args.ray_workers, ray_address=args.address,
                       collision_terminal=not args.collisions_continue, stage=from_args(args),
                       stage1_scale=tuple(args.stage1_scale), eval_every=args.eval_every,
                       snapshots=args.snapshots, carry_optimizer=args.carry_optimizer,
                       learner=Learner(likelihood=args.likelihood, kl_check=args.kl_check,
                                       fields=args.fields, actor_moments=args.actor_moments),
                       ppo=PPOConfig(bf16=args.precision == "bf16" or (
                           args.precision == "auto" and fast_bf16(args.device))))

def _run(args: argparse.Namespace, out: Path) -> int:
    import torch

    from cacda_bench.train.curves import plot_runs
    from cacda_bench.train.trainer import CHECKPOINT, METRICS, Trainer

    if args.device.startswith("cuda") and not torch.cuda.is_available():
        raise UserInputError(f"--device {args.device}: no CUDA device is available here")
    cfg = train_config(args)
    if args.resume and args.precision == "auto" and (out / "config.json").is_file():
        recorded = json.loads((out / "config.json").read_text()).get("ppo", {}).get("bf16")
        if isinstance(recorded, bool) and recorded != cfg.ppo.bf16:  # as the run computed until now
            cfg = dataclasses.replace(cfg, ppo=dataclasses.replace(cfg.ppo, bf16=recorded))
    if not args.resume:  # a resume reads the folder it names (its checkpoint's absence is named below)
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise UserInputError(f"--out {out}: cannot create the run's folder ({exc.strerror})") from None
    if not args.resume and (out / CHECKPOINT).exists():
        raise UserInputError(f"{out / CHECKPOINT} exists: pass --resume to continue it, or choose "
                             "another --out")
    if not args.resume:
        found = [f for f in ("config.json", METRICS, "policy.pt", "selected.pt") if (out / f).exists()]
        if found:
            owner = ""
            with contextlib.suppress(OSError, ValueError, KeyError, TypeError):
                owner = f" (method {json.loads((out / 'config.json').read_text())['method']})"
            raise UserInputError(f"{out}: holds another run's files{owner}: {', '.join(found)}; a new run "
                                 "needs an empty or new --out (nothing was changed)")
    t_max = cfg.stage.t_max
    if t_max >= 1 and cfg.budget % t_max:  # (a t_max below 1 is refused by the trainer, by name)
        iters = -(-cfg.budget // t_max)
        print(f"note: training goes in whole iterations of at least {t_max} samples (--t-max): --budget "
              f"{cfg.budget} ends after {iters} iteration(s), at least {iters * t_max} samples",
              file=sys.stderr)
    if args.carry_optimizer and not args.resume:
        raise UserInputError("--carry-optimizer: only with --resume (it applies to the new stage that a "
                             "resume with another setting starts)")
    trainer = Trainer(cfg, out)
    if args.resume:
        trainer.load(out / CHECKPOINT)
    more = None
    if args.stop_at_iteration is not None:
        if args.stop_at_iteration < trainer.iteration:
            raise UserInputError(f"--stop-at-iteration {args.stop_at_iteration}: the run is at iteration "
                                 f"{trainer.iteration} already")
        more = args.stop_at_iteration - trainer.iteration
    bar = None
    if not args.quiet:
        from tqdm import tqdm

        bar = tqdm(total=cfg.budget, initial=trainer.samples, unit="samples", dynamic_ncols=True,
                   desc=args.method)

    def progress(done: int, total: int) -> None:
        if bar is not None:
            bar.n = min(done, total)
            bar.refresh()

    trainer.run(progress, max_iterations=more)
    if bar is not None:
        bar.close()
    if (out / METRICS).exists():
        plot_runs({args.method: out / METRICS}, out / "curve.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
