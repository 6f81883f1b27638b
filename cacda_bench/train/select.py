"""Model selection after training, on the training scenes only, with more episodes than the
trainer's in-loop selection.

The trainer keeps every evaluated stage-2 actor in `RUN/snapshots/` (`--snapshots`); this flies
each of them, and the in-loop selected `policy.pt`, in the 2-D simulator on the given training
scenes (default both of Table 3's: stage 1's open crossing and stage 2's obstacle field, for every
method alike), one mean-action episode and `--sampled` sampled-action episodes per UAV and scene
(the `--top` snapshots of each stage by the in-loop score only, as each costs ~20 s of a core;
in-loop scores of stages in different 2-D models do not compare), and writes `RUN/selected.pt`
(the best by arrivals minus collisions, summed over the scenes; the mean action and the sampled
ones weigh equally; later wins ties) with `RUN/selection.json` (every candidate's rates). Every
candidate flies in the motion and visibility models of the run's last stage (train/sim2d/), the
most bench-like it trained in (or `--like FILE`'s stage, another run's, so that runs whose last stages
differ compare on the same terms), so that actors of earlier stages (e.g. the unicycle's) compete on
the same terms; where that stage turned or shifted its layout (`--rotate-layout`, `--shift-layout`)
or redrew its obstacles (`--random-obstacles`), every candidate flies the obstacle scenes so moved
and redrawn, the mean action in the trainer's ROTATED_EVALS fixed draws. `--crossing-scales` flies
stage 1's crossing at several sizes (its starts and goals scaled about the centre, as CRL's
`--stage1-scale` trains it) and scores their mean: Table 3's 18 m circle alone never brings the close
encounters of a small crossing, where stage-2 actors lose what stage 1 taught them; `--crossing-uavs`
flies each of those sizes sparse too (random subsets of the 12 UAVs, as `--rehearsal-uavs` trains).
The sampled episodes draw every candidate's actions with the same `--sigma` (default 0.3, the noise
every older run trained with), whatever noise it trained with (`train --sigma`), so that a
candidate's score does not rise merely because it trained, and so is sampled, with less noise.
`--repeats R` flies every candidate R times, repeat k with seeds 2k (the mean action's random layouts
and subsets) and 2k+1 (the sampled episodes'), the same for every candidate, and scores the mean, with
the standard error of the repeats' spread (repeat 0 is the one-shot selection's flight; the mean action
in a fixed layout flies the same every time); with `--finalists K` every candidate flies once and only
the K best distinct actors of that flight (a stage's in-loop file and its snapshot count once) fly the
other repeats, the choice being the best of those K by their means (experiments/train/README.md
measured a candidate's one-shot score to vary by 0.03-0.21 between repeats,
experiments/train/selection_noise_*.md). The bench's evaluation scenes 1-3 are never flown here.

    python -m cacda_bench.train.select experiments/train/cacda-crl [--sampled 2] [--top 8]
        [--scenes stage1 stage2] [--crossing-scales 0.33 0.67 1] [--crossing-uavs 4 12] [--sigma 0.3]
        [--repeats 1] [--finalists 0]
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
from functools import partial
from pathlib import Path
from typing import Any

import torch

from cacda_bench.errors import UserInputError
from cacda_bench.model.scene import load_scene
from cacda_bench.policies.files import SELECTED, read_checkpoint, write_compressed
from cacda_bench.policies.learned import load_policy
from cacda_bench.policies.network import ActorCritic
from cacda_bench.task.layout import FIXED_LAYOUT, Layout
from cacda_bench.train.sim2d import check_uavs
from cacda_bench.train.trainer import ROTATED_EVALS, SIGMA, check_sigma, evaluate_policy, mean_action_envs

SELECTION = "selection.json"
TRAINING_SCENES = ("stage1", "stage2")


def candidates(run: Path, top: int = 0) -> list[Path]:
    """The run's snapshots (when `top` > 0, the `top` best of each stage by the trainer's in-loop
    score, and the snapshot that the run's last selection chose, so that a run trained on never loses
    the candidate already found best to the noisy in-loop ranking), oldest first, the in-loop selected
    actors of its earlier LiDAR stages, and its in-loop selected policy."""
    snaps = sorted((run / "snapshots").glob("iter*.pt"))
    if top > 0 and len(snaps) > top:
        scores: dict[int, tuple[str, float]] = {}
        metrics = run / "metrics.jsonl"
        if metrics.is_file():
            for line in metrics.read_text().splitlines():
                r = json.loads(line)
                if "eval_score" in r:
                    scores[int(r["iteration"])] = (str(r.get("stage")), float(r["eval_score"]))
        by_stage: dict[str, list[Path]] = {}
        for p in snaps:
            by_stage.setdefault(scores.get(int(p.stem[4:]), ("?", 0.0))[0], []).append(p)
        kept: list[Path] = []
        for group in by_stage.values():
            ranked = sorted(group, key=lambda p: (scores.get(int(p.stem[4:]), ("?", -1e9))[1], p.stem),
                            reverse=True)
            kept += ranked[:top]
        last = run / "selection.json"  # its file may be policy.pt, since rewritten: go by iteration
        if last.is_file() and "selected_iteration" in (prev := json.loads(last.read_text())):
            chosen = run / "snapshots" / f"iter{int(prev['selected_iteration']):05d}.pt"
            if chosen in snaps and chosen not in kept:
                kept.append(chosen)
        snaps = sorted(kept)
    # the in-loop selected actors of earlier LiDAR stages (e.g. policy_stage2.pt before a stage in
    # another 2-D model; not CRL's policy_stage1.pt, the partial network), then the run's own
    earlier = sorted(p for p in run.glob("policy_stage*.pt") if p.name != "policy_stage1.pt")
    policy = run / "policy.pt"
    return snaps + earlier + ([policy] if policy.is_file() else [])


def _fly(model: ActorCritic, comm: bool, scene: str, sampled: int, max_steps: int, motion: str,
         visibility: str, layout: Layout, scale: float,
         uavs: tuple[int, int] | None = None, seed: int = 0,
         comm_range: float | None = None, goal_floor: float = 0.0) -> dict[str, Any]:
    """One scene's mean-action and sampled episodes, and its score (arrivals minus collisions); with
    `uavs`, ROTATED_EVALS mean-action episodes, each with its own subset of the UAVs. Repeat `seed`
    draws other layouts, subsets and action noise (the mean action in a fixed layout flies the same)."""
    kw: dict[str, Any] = dict(lidar=True, comm=comm, comm_range=comm_range, goal_floor=goal_floor,
                              max_steps=max_steps,
                              motion=motion, visibility=visibility, scale=(scale, scale), layout=layout,
                              uavs=uavs)
    det = evaluate_policy(model, scene, n_envs=mean_action_envs(layout, uavs), deterministic=True,
                          seed=2 * seed, **kw)
    smp = (evaluate_policy(model, scene, n_envs=sampled, deterministic=False, seed=2 * seed + 1, **kw)
           if sampled else None)
    s = det["success_rate"] - det["collision_rate"]
    if smp is not None:
        s = (s + smp["success_rate"] - smp["collision_rate"]) / 2
    return {"mean_action": det, "sampled": smp, "score": s}


def score_candidate(model: ActorCritic, comm: bool, scenes: tuple[str, ...], sampled: int,
                    max_steps: int, motion: str = "unicycle", visibility: str = "full",
                    layout: Layout = FIXED_LAYOUT, crossing_scales: tuple[float, ...] = (1.0,),
                    crossing_uavs: tuple[int, int] | None = None, seed: int = 0,
                    comm_range: float | None = None, goal_floor: float = 0.0) -> dict[str, Any]:
    """The candidate's score summed over `scenes`; an obstacle-free scene (stage 1's crossing) scores the
    mean over its `crossing_scales`, flown by `crossing_uavs` of its UAVs (None: all), the obstacle
    field as the run's last stage moved and redrew it, the neighbour seen within its `comm_range`, each
    goal at least its `goal_floor` away; `seed` 0 is the selection's first repeat."""
    out: dict[str, Any] = {"score": 0.0}
    for scene in scenes:
        moved = bool(load_scene(scene).obstacles)  # the stage that turned or shifted is the obstacle field's
        here = layout if moved else FIXED_LAYOUT
        uavs = None if moved else crossing_uavs
        fly = partial(_fly, model, comm, scene, sampled, max_steps, motion, visibility, here, uavs=uavs,
                      seed=seed, comm_range=comm_range, goal_floor=goal_floor)
        if moved or crossing_scales == (1.0,):
            out[scene] = fly(1.0)
        else:
            by = {f"{k:g}": fly(k) for k in crossing_scales}
            out[scene] = {"by_scale": by, "score": sum(r["score"] for r in by.values()) / len(by)}
        out["score"] += out[scene]["score"]
    return out


def mean_se(xs: list[float]) -> tuple[float, float]:
    """The mean of `xs` and its standard error (sample standard deviation / sqrt(n)); at least 2 values."""
    if len(xs) < 2:
        raise ValueError(f"a standard error needs at least 2 values, got {len(xs)}")
    return statistics.fmean(xs), statistics.stdev(xs) / math.sqrt(len(xs))


def pooled(reps: list[dict[str, Any]], scenes: tuple[str, ...]) -> dict[str, Any]:
    """A candidate's score over repeats of its episodes: the mean of the repeats' scores, each scene's
    mean, and the standard error of the mean from the repeats' spread (`score_se`)."""
    scores = [float(r["score"]) for r in reps]
    mean, se = mean_se(scores)
    out: dict[str, Any] = {"score": mean, "score_se": se, "scores": scores}
    for scene in scenes:
        out[scene] = {"score": sum(float(r[scene]["score"]) for r in reps) / len(reps),
                      "repeats": [r[scene] for r in reps]}
    return out


def same_actor(a: dict[str, Any], b: dict[str, Any]) -> bool:
    """Whether two policy files hold the same actor (equal weights)."""
    return a["actor"].keys() == b["actor"].keys() and all(torch.equal(a["actor"][k], b["actor"][k])
                                                          for k in a["actor"])


def beats(row: dict[str, Any], best: dict[str, Any]) -> bool:
    """Whether candidate `row` displaces `best`: a higher score, or an equal one from a later iteration.
    Scores are sums of rates with denominators of a few dozen episodes, so two candidates with the same
    rates can differ in the last bits by the order of the sums; they compare to 1e-9."""
    a, b = round(float(row["score"]), 9), round(float(best["score"]), 9)
    return a > b or (a == b and int(row["iteration"]) >= int(best["iteration"]))


def select(run: Path, scenes: tuple[str, ...] = TRAINING_SCENES, sampled: int = 2, top: int = 8,
           max_steps: int = 1000, log: Any = print,
           crossing_scales: tuple[float, ...] = (1.0,),
           crossing_uavs: tuple[int, int] | None = None, sigma: float = SIGMA,
           like: Path | None = None, repeats: int = 1, finalists: int = 0) -> dict[str, Any]:
    check_sigma(sigma, "--sigma")
    if repeats < 1:
        raise UserInputError(f"--repeats {repeats}: expected at least 1")
    if finalists < 0 or (finalists and repeats < 2):
        raise UserInputError(f"--finalists {finalists}: expected 0 (every candidate flies every repeat), or "
                             "K >= 1 with --repeats of at least 2")
    for s in scenes:
        if not s.startswith("stage"):
            raise UserInputError(f"--scenes {s}: selection uses training scenes only (stage1, stage2)")
    if not crossing_scales or not all(0.0 < k <= 1.0 for k in crossing_scales):
        raise UserInputError(f"--crossing-scales {' '.join(map(str, crossing_scales))}: expected factors "
                             "in (0, 1] (stage 1's scale randomization draws from within it)")
    if "stage1" in scenes:
        check_uavs(crossing_uavs, load_scene("stage1").n_uavs, "--crossing-uavs")
    paths = candidates(run, top)
    if not paths:
        raise UserInputError(f"{run}: no snapshots and no policy.pt to select from")
    # the models of the run's last stage (older files: unicycle, before 7: full), or of
    # `like`'s, so that runs whose last stages differ compare on the same terms
    snaps = [p for p in paths if p.parent.name == "snapshots"]
    if like is not None and not like.is_file():
        raise UserInputError(f"--like {like}: no such policy file")
    last = read_checkpoint(like if like is not None else
                           run / "policy.pt" if (run / "policy.pt").is_file() else max(snaps or paths))
    motion, visibility = str(last.get("motion", "unicycle")), str(last.get("visibility", "full"))
    layout = Layout.of(last)  # older files hold the fixed layout's parts
    comm_range = last.get("comm_range")  # older files: None, the neighbour at any distance
    goal_floor = float(last.get("goal_floor") or 0.0)  # older files: 0, the goal as it is
    log(f"every candidate flies in the 2-D models {motion}/{visibility}"
        + (", the obstacle field turned" if layout.rotate else "")
        + (f", the layout shifted within {layout.shift:g} m" if layout.shift else "")
        + (", the obstacles redrawn" if layout.random_obstacles else "")
        + (" and scattered" if layout.scatter_obstacles else "")
        + (f", {layout.moving_obstacles} moving obstacles" if layout.moving_obstacles else "")
        + (f", {layout.goal_obstacles} obstacles near the goals" if layout.goal_obstacles else "")
        + (f", {layout.goal_starts:g} of the UAVs started near their goals" if layout.goal_starts else "")
        + (f", the neighbour seen within {comm_range:g} m" if comm_range is not None else "")
        + (f", each goal seen at least {goal_floor:g} m away" if goal_floor else ""))

    def fly(p: Path, seeds: range) -> tuple[dict[str, Any], list[dict[str, Any]]]:
        ck, model = load_policy(p)
        model.sigma = sigma  # the sampled episodes' noise, the same for every candidate
        with torch.no_grad():
            return ck, [score_candidate(model, bool(ck.get("comm", True)), scenes, sampled, max_steps, motion,
                                        visibility, layout, crossing_scales, crossing_uavs, seed=k,
                                        comm_range=comm_range, goal_floor=goal_floor)
                        for k in seeds]

    def show(row: dict[str, Any]) -> None:
        se = f" ± {row['score_se']:.3f}" if "score_se" in row else ""
        log(f"{row['file']}: iteration {row['iteration']}, score {row['score']:+.3f}{se} "
            + " ".join(f"{s} {row[s]['score']:+.2f}" for s in scenes))

    # every candidate flies seed 0 (with finalists) or all the repeats; the finalists, the best by seed 0,
    # fly the rest of the repeats, and only they can be chosen
    rows, cks, firsts = [], [], []
    for p in paths:
        ck, reps = fly(p, range(1 if finalists else repeats))
        row = {"file": str(p.relative_to(run)), "iteration": ck["selected"]["iteration"],
               "samples": ck["selected"]["samples"], **(reps[0] if len(reps) == 1 else pooled(reps, scenes))}
        rows.append(row)
        cks.append(ck)
        firsts.append(reps[0])
        show(row)
    eligible = list(range(len(rows)))
    if finalists:
        order = sorted(eligible, key=lambda i: (round(float(rows[i]["score"]), 9), int(rows[i]["iteration"])),
                       reverse=True)
        picked: list[int] = []  # K distinct actors: a stage's in-loop file is often one of its snapshots
        for i in order:
            if len(picked) < finalists and not any(same_actor(cks[i], cks[j]) for j in picked):
                picked.append(i)
        eligible = sorted(picked)
        for i in eligible:
            _, more = fly(paths[i], range(1, repeats))
            rows[i] = {**{k: rows[i][k] for k in ("file", "iteration", "samples")},
                       "finalist": True, **pooled([firsts[i], *more], scenes)}
            show(rows[i])
    best = None
    for i in eligible:
        if best is None or beats(rows[i], best[0]):
            best = (rows[i], cks[i])
    assert best is not None
    # the run's state as policy.pt records it (how far it got), with the chosen actor
    chosen = best[1]
    state = read_checkpoint(run / "policy.pt") if (run / "policy.pt").is_file() else chosen
    like_name = None if like is None else str(like)
    how = {"by": "train.select", "like": like_name, "scenes": list(scenes), "repeats": repeats,
           "finalists": finalists, "sigma": sigma, "motion": motion, "visibility": visibility,
           **layout.fields(), "comm_range": comm_range, "goal_floor": goal_floor,
           "crossing_scales": list(crossing_scales),
           "crossing_uavs": None if crossing_uavs is None else list(crossing_uavs)}
    # the bench flies the chosen actor with the communication range and goal floor it was chosen under
    write_compressed(state | {"actor": chosen["actor"], "comm_range": comm_range, "goal_floor": goal_floor,
                              "selected": chosen["selected"] | how}, run / SELECTED)
    result = {"scenes": list(scenes), "like": like_name, "sampled_envs": sampled, "repeats": repeats,
              "finalists": finalists, "sigma": sigma, "top": top,
              "max_steps": max_steps, "motion": motion, "visibility": visibility, **layout.fields(),
              "comm_range": comm_range, "goal_floor": goal_floor,
              "crossing_scales": list(crossing_scales),
              "crossing_uavs": None if crossing_uavs is None else list(crossing_uavs),
              "selected": best[0]["file"], "selected_iteration": best[0]["iteration"],
              "candidates": rows}
    (run / SELECTION).write_text(json.dumps(result, indent=1) + "\n")
    return result


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m cacda_bench.train.select", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", type=Path, help="a training run folder (experiments/train/METHOD)")
    ap.add_argument("--scenes", nargs="+", default=list(TRAINING_SCENES))
    ap.add_argument("--sampled", type=int, default=2, help="sampled-action environments per scene")
    ap.add_argument("--top", type=int, default=8,
                    help="fly only each stage's snapshots with the best in-loop scores (0: all)")
    ap.add_argument("--max-steps", type=int, default=1000)
    ap.add_argument("--crossing-scales", type=float, nargs="+", default=[1.0], metavar="K",
                    help="fly stage 1's crossing scaled by each factor K (its starts and goals about the "
                         "centre, as --stage1-scale trains) and score its mean (default: 1, Table 3's size)")
    ap.add_argument("--crossing-uavs", type=int, nargs=2, default=None, metavar=("LO", "HI"),
                    help=f"fly each of those crossings in {ROTATED_EVALS} mean-action episodes, each "
                         "keeping its own random LO..HI of the 12 UAVs, as --rehearsal-uavs trains "
                         "(default: one episode with all 12)")
    ap.add_argument("--sigma", type=float, default=SIGMA,
                    help="the sampled episodes' action noise, the same for every candidate (default 0.3)")
    ap.add_argument("--like", type=Path, default=None, metavar="FILE",
                    help="fly every candidate in the 2-D models and layout of FILE's stage (a policy file of "
                         "another run) instead of this run's last stage's, to compare runs on the same terms")
    ap.add_argument("--repeats", type=int, default=1, metavar="R",
                    help="fly every candidate R times, each repeat with its own layouts, UAV subsets and "
                         "action noise (repeat k: seeds 2k and 2k+1; the mean action in a fixed layout flies "
                         "the same), and score the mean, with its standard error (default 1)")
    ap.add_argument("--finalists", type=int, default=0, metavar="K",
                    help="fly every candidate once (seed 0) and only the K best distinct actors of that "
                         "flight the rest of --repeats, choosing among those K (default 0: every candidate "
                         "flies every repeat)")
    ap.add_argument("--threads", type=int, default=1)
    args = ap.parse_args(argv)
    try:
        if not args.run.is_dir():
            raise UserInputError(f"{args.run}: no such run folder")
        if args.sampled < 0 or args.top < 0:
            raise UserInputError(f"--sampled and --top must be >= 0, got {args.sampled}, {args.top}")
        for flag, value in (("--max-steps", args.max_steps), ("--threads", args.threads)):
            if value < 1:  # episodes of no step would score every candidate 0 and still write a selection
                raise UserInputError(f"{flag} {value}: expected an integer >= 1")
        torch.set_num_threads(args.threads)
        r = select(args.run, tuple(args.scenes), args.sampled, args.top, args.max_steps,
                   crossing_scales=tuple(args.crossing_scales),
                   crossing_uavs=None if args.crossing_uavs is None else tuple(args.crossing_uavs),
                   sigma=args.sigma, like=args.like, repeats=args.repeats, finalists=args.finalists)
    except UserInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"selected {r['selected']} (iteration {r['selected_iteration']}) -> {args.run / SELECTED}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
