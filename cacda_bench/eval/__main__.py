"""`python -m cacda_bench.eval SCENE [--trials N] [--methods ...] [--seed S] [--out DIR]
[--workers K] [--backend local|ray] [--check FILE]`

Runs N seeded trials per method on the bench (each with §4.1's height noise), in parallel
processes, and writes DIR/results.json, DIR/results.md (Table 5's layout), DIR/config.json and a
trajectory figure per method. The results are the same bytes whatever the workers or backend:
trial i of a method uses seed S + i and results are gathered in trial order.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from collections.abc import Iterator
from datetime import datetime
from pathlib import Path
from typing import Any

from cacda_bench.errors import UserInputError
from cacda_bench.eval.runner import ALL_METHODS, METHODS, TrialOutcome, TrialSpec
from cacda_bench.model.scene import SceneSpec
from cacda_bench.policies.orca import ORCA_METHODS
from cacda_bench.sim.bench import BenchConfig

RAY_MISSING = "--backend ray needs Ray: pip install 'cacda_bench[ray]'"


def parse(argv: list[str] | None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(prog="python -m cacda_bench.eval", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("scene", nargs="?", default=None,
                    help="a scene name (scene2), id (scene2_v1) or file; or a family: "
                         "family:NAME[:key=value,...] with --seeds (--families lists them)")
    ap.add_argument("--trials", type=int, default=None,
                    help="seeded trials per method of a scene (default 20); a family flies one per seed")
    ap.add_argument("--seeds", default=None, metavar="A-B",
                    help="a family's seeds, one trial of each method per generated scene "
                         "(e.g. 0-99, 3,7,10-12)")
    ap.add_argument("--families", action="store_true", help="list the scene families and their parameters")
    ap.add_argument("--write-scenes", type=Path, default=None, metavar="DIR",
                    help="write a family's generated scenes (--seeds) to DIR as scene files, and fly nothing")
    ap.add_argument("--methods", nargs="+", default=list(ALL_METHODS),
                    help="methods to fly, separated by spaces or commas (default: Table 5's four; "
                         "nh-orca-tracking, NH-ORCA's tracking-polygon variant, on request)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None)
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--backend", choices=("local", "ray"), default="local")
    ap.add_argument("--address", default=None, help="Ray cluster address (with --backend ray)")
    ap.add_argument("--policy", action="append", default=[], metavar="METHOD=FILE",
                    help="fly this policy file for a learned method "
                    "(default: the shipped actor, cacda_bench/policies/shipped/METHOD.pt)")
    ap.add_argument("--check", type=Path, default=None)
    ap.add_argument("--log", default="", help="comma list of mcap, rerun: per-trial logs in OUT/logs/")
    ap.add_argument("--log-full-scans", action="store_true",
                    help="log every 25 ms LiDAR scan (1025 beams), not just the policy's 10 Hz ones")
    ap.add_argument("--rerun", choices=("save", "spawn", "serve", "connect"), default=None,
                    help="save .rrd files (default without a display), spawn a viewer, serve to a browser, "
                         "or connect to a running viewer (127.0.0.1:--rerun-port); every worker streams to "
                         "the one viewer (if there is none: .rrd files)")
    ap.add_argument("--rerun-bind", default="127.0.0.1", help="address the served viewer listens on")
    ap.add_argument("--rerun-port", type=int, default=9876, help="the viewer's gRPC port")
    ap.add_argument("--rerun-web-port", type=int, default=9090, help="the served web viewer's HTTP port")
    ap.add_argument("--force", action="store_true",
                    help="--out may hold an earlier evaluation: its outputs (results, config, timing, "
                         "figures, logs) are replaced; nothing else there is touched")
    ap.add_argument("--quiet", action="store_true")
    return ap.parse_args(argv)


def main(argv: list[str] | None = None) -> int:
    args = parse(argv)
    try:
        if args.families:
            from cacda_bench.model.families import describe

            print(describe())
            return 0
        if args.scene is None:
            raise UserInputError("a scene (or family:NAME with --seeds, or --families) is required")
        if args.write_scenes is not None:
            return write_scenes(args)
        return run(args)
    except UserInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


def _validate(args: argparse.Namespace) -> tuple[SceneSpec, Path, dict | None]:
    from cacda_bench.eval.report import load_check
    from cacda_bench.model.scene import load_scene
    from cacda_bench.policies.learned import LearnedPolicy, policy_files

    if args.trials is not None and args.trials <= 0:
        raise UserInputError(f"--trials must be >= 1, got {args.trials}")
    if args.workers <= 0:
        raise UserInputError(f"--workers must be >= 1, got {args.workers}")
    if args.seed < 0:
        raise UserInputError(f"--seed must be >= 0 (trial i flies seed S + i), got {args.seed}")
    if args.backend == "ray":
        import importlib.util

        if importlib.util.find_spec("ray") is None:  # before --out is touched
            raise UserInputError(RAY_MISSING)
    elif args.address is not None:
        raise UserInputError(f"--address {args.address}: a Ray cluster's address, for --backend ray only")
    for flag, port in (("--rerun-port", args.rerun_port), ("--rerun-web-port", args.rerun_web_port)):
        if not 1 <= port <= 65535:
            raise UserInputError(f"{flag} {port}: expected a TCP port in 1-65535")
    args.family = None
    if args.scene.startswith("family:"):
        from cacda_bench.model.families import generate, label, parse_seeds
        from cacda_bench.model.families import parse as parse_family

        name, params = parse_family(args.scene)
        if args.seeds is None:
            raise UserInputError(f"{args.scene}: a family needs --seeds (e.g. --seeds 0-99)")
        seeds = parse_seeds(args.seeds)
        args.family = {"name": name, "params": params, "label": label(name, params), "seeds": seeds,
                       "scenes": [generate(name, params, s) for s in seeds]}
        if args.trials is not None:
            raise UserInputError(f"--trials {args.trials}: a family flies one trial of each method per seed "
                                 f"of --seeds ({len(seeds)} here); leave --trials out")
        args.trials = len(seeds)
    elif args.seeds is not None:
        raise UserInputError(f"--seeds {args.seeds}: seeds are for a family's scenes (family:NAME); a scene "
                             "file flies --trials trials from --seed")
    elif args.trials is None:
        args.trials = 20
    methods = [m for item in args.methods for m in item.split(",") if m]
    for m in methods:
        if m not in METHODS:
            raise UserInputError(f"unknown method {m!r}; choose from {', '.join(METHODS)}")
    twice = sorted({m for m in methods if methods.count(m) > 1})
    if twice:
        raise UserInputError(f"--methods: {', '.join(twice)} given more than once")
    args.methods = methods
    scene = args.family["scenes"][0] if args.family else load_scene(args.scene)
    args.policy_paths = {m: str(f) for m, f in policy_files(args.policy).items()}
    # forked workers must not inherit an OpenMP pool (they hang in it): torch on one thread
    import torch

    torch.set_num_threads(1)
    args.policy_info = {}
    args.policy_files = {}  # absolute, for the trial workers; the info records the file as shown
    for m in args.methods:
        if m not in ORCA_METHODS:  # a missing, untrained or mismatched policy fails here, before any trial
            f = args.policy_paths.get(m)
            pol = LearnedPolicy(m, Path(f) if f else None)
            args.policy_info[m], args.policy_files[m] = pol.info, str(pol.path.resolve())
    bands = load_check(args.check) if args.check else None
    if bands is not None:  # before any trial: a band of a method this run does not fly can never pass
        absent = sorted(set(bands) - set(methods))
        if absent:
            raise UserInputError(f"{args.check}: bands for {', '.join(absent)}, which this run does not fly "
                                 f"(--methods {' '.join(methods)})")
    kinds = tuple(k for k in args.log.split(",") if k)
    for k in kinds:
        if k not in ("mcap", "rerun"):
            raise UserInputError(f"--log {args.log}: unknown log kind {k!r}; use mcap and/or rerun")
    args.log_kinds = kinds
    if args.rerun is not None and "rerun" not in kinds:
        raise UserInputError(f"--rerun {args.rerun}: the viewer shows the trials' Rerun logs; add "
                             "--log rerun")
    if args.log_full_scans and not kinds:
        raise UserInputError("--log-full-scans: it sets what the logs hold; add --log mcap and/or rerun")
    if args.rerun is None:
        args.rerun = "spawn" if os.environ.get("DISPLAY") else "save"
    stem = f"family-{args.family['name']}" if args.family else scene.id
    out = args.out or Path("runs") / f"{stem}_{datetime.now().strftime('%Y%m%d-%H%M%S')}"
    earlier = _outputs(out)
    if out.is_dir() and any(out.iterdir()):
        if not args.force:
            raise UserInputError(f"--out {out}: not empty (an earlier run's files are there); choose another "
                                 "folder, or pass --force to replace an earlier evaluation's outputs")
        others = sorted(p.name for p in out.iterdir() if p not in earlier)
        if others:
            raise UserInputError(f"--out {out}: holds files that are no evaluation's outputs "
                                 f"({', '.join(others[:5])}); --force replaces only those of an evaluation")
        import shutil

        for p in earlier:
            shutil.rmtree(p) if p.is_dir() else p.unlink()
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".write_test"
        probe.write_text("")
        probe.unlink()
        if args.log:
            (out / "logs").mkdir(exist_ok=True)
            probe = out / "logs" / ".write_test"
            probe.write_text("")
            probe.unlink()
    except OSError as exc:
        raise UserInputError(f"--out {out}: not writable ({exc.strerror})") from None
    return scene, out, bands


def run(args: argparse.Namespace) -> int:
    scene, out, bands = _validate(args)
    from cacda_bench.eval.report import (
        apply_check,
        summarize,
        table_md,
        trajectory_figure,
        write_json,
    )

    cfg = BenchConfig()
    log_dir = str(out / "logs") if args.log_kinds else None
    mode, url = args.rerun, None
    if "rerun" in args.log_kinds and mode in ("spawn", "serve", "connect"):  # one viewer for every worker
        from cacda_bench.record.viewer import start

        viewer, line = start(mode, args.rerun_bind, args.rerun_port, args.rerun_web_port)
        print(line if viewer else f"{line}: saving .rrd files in {log_dir} instead", file=sys.stderr)
        mode, url = ("connect", viewer.url) if viewer else ("save", None)
    fam = args.family
    seeds = fam["seeds"] if fam else [args.seed + i for i in range(args.trials)]
    scenes = fam["scenes"] if fam else [scene] * args.trials
    specs = [TrialSpec(scenes[i], m, seeds[i], i, log_dir, args.log_kinds, mode,
                       args.log_full_scans, args.policy_files.get(m), rerun_url=url)
             for m in args.methods for i in range(args.trials)]
    scene_id = fam["label"] if fam else scene.id
    write_json(out / "config.json", {"scene": scene_id, "scene_file": scene_record(scene, fam),
                                     "trials": args.trials, "seed": args.seed,
                                     "methods": args.methods, "policies": args.policy_info,
                                     "bench": dataclasses.asdict(cfg),
                                     "command": " ".join(["python -m cacda_bench.eval", *sys.argv[1:]])})
    outcomes = {}
    partial = False
    t0 = time.perf_counter()
    bar = sim_bar = None
    args.progress_tick = None
    if not args.quiet:  # the trials done, and beside them the simulated seconds flown (with their rate)
        from tqdm import tqdm

        from cacda_bench.eval import runner

        bar = tqdm(total=len(specs), unit="trial", desc=scene.id, dynamic_ncols=True, position=0)
        sim_bar = tqdm(unit=" sim s", desc="simulated", dynamic_ncols=True, position=1,
                       bar_format="{desc}: {n:.0f} s [{elapsed}, {rate_fmt}]")
        if args.workers > 1 and args.backend == "local":
            import multiprocessing as mp

            shared = mp.get_context("fork").Value("d", 0.0)
            runner.PROGRESS["value"] = shared

            def tick() -> None:
                if shared.value > sim_bar.n:
                    sim_bar.update(shared.value - sim_bar.n)
            args.progress_tick = tick
        elif args.backend == "local":
            runner.PROGRESS["callback"] = sim_bar.update
    import signal

    from cacda_bench.eval.runner import STOP, request_stop

    old = {g: signal.signal(g, request_stop) for g in (signal.SIGINT, signal.SIGTERM)}
    try:
        for o in _execute(specs, cfg, args):
            if o.interrupted:
                continue
            outcomes[(o.spec.method, o.spec.index)] = o
            if bar is not None:
                bar.update(1)
    except KeyboardInterrupt:  # a second Ctrl-C, or one the backend raised
        request_stop(signal.SIGINT)
    finally:
        for g, h in old.items():
            signal.signal(g, h)
        if bar is not None:
            bar.close()
        if sim_bar is not None:
            if args.progress_tick is not None:
                args.progress_tick()
            sim_bar.close()
            from cacda_bench.eval import runner

            runner.PROGRESS.update(value=None, callback=None)
    if STOP["flag"]:
        partial = True
        print("interrupted: writing the completed trials, marked partial", file=sys.stderr)
    per_method = {m: [dict(seed=seeds[i], **({"scene": scenes[i].id} if fam else {}),
                           **_trial_row(outcomes[(m, i)]))
                      for i in range(args.trials) if (m, i) in outcomes] for m in args.methods}
    res = summarize(scene_id, args.trials, seeds[0], per_method, partial)
    res["policies"] = args.policy_info
    res["scene_file"] = scene_record(scene, fam)
    if fam:
        from cacda_bench.eval.report import family_aggregates

        res["family"] = {"name": fam["name"], "params": fam["params"], "label": fam["label"],
                         "seeds": args.seeds}
        res["aggregates"] = family_aggregates(per_method, fam["label"])
    write_json(out / "results.json", res)
    (out / "results.md").write_text(table_md(res))
    write_json(out / "timing.json", {"wall_s": time.perf_counter() - t0, "workers": args.workers,
                                     "backend": args.backend})
    for m in args.methods:
        if (m, 0) in outcomes:
            o = outcomes[(m, 0)]
            trajectory_figure(out / f"trajectories_{m}.png", scene, m, o.tracks, o.dyn_tracks, o.events)
    if not args.quiet:
        from rich.console import Console
        from rich.markdown import Markdown

        Console().print(Markdown(table_md(res)))
        print(f"results in {out}")
    if bands is not None:
        failures = apply_check(res, bands)
        if failures:
            print("check failed:\n  " + "\n  ".join(failures), file=sys.stderr)
            return 1
        print(f"check passed: {args.check}")
    return (128 + int(STOP["signum"] or signal.SIGINT)) if partial else 0  # 130 SIGINT, 143 SIGTERM


def _outputs(out: Path) -> list[Path]:
    """What an evaluation writes in its folder (what --force may replace)."""
    if not out.is_dir():
        return []
    names = {"results.json", "results.md", "config.json", "timing.json", "logs"}
    return [p for p in out.iterdir() if p.name in names or (p.name.startswith("trajectories_")
                                                             and p.suffix == ".png")]


def scene_record(scene: SceneSpec, family: dict | None = None) -> dict[str, str]:
    """The scene file flown: a shipped one as `scenes/FILE` (the same in a checkout and a wheel
    install), any other by its absolute path; and the sha256 of its bytes. A family's scenes: the
    family's spec and seeds (each scene is regenerated from them bit for bit)."""
    import hashlib

    from cacda_bench.paths import scenes_dir

    if family is not None:
        return {"family": family["label"], "seeds": ",".join(map(str, family["seeds"]))}
    path = scene.path.resolve()
    shipped = scenes_dir().resolve()
    shown = f"scenes/{path.relative_to(shipped)}" if path.is_relative_to(shipped) else str(path)
    return {"path": shown, "sha256": hashlib.sha256(path.read_bytes()).hexdigest()}


def write_scenes(args: argparse.Namespace) -> int:
    """--write-scenes DIR: a family's scenes for --seeds as files DIR/NAME_v1.yaml (loadable as any)."""
    from cacda_bench.model.families import parse as parse_family
    from cacda_bench.model.families import parse_seeds, scene_yaml

    if not args.scene.startswith("family:"):
        raise UserInputError(f"--write-scenes: {args.scene} is not a family (family:NAME[:key=value,...])")
    if args.seeds is None:
        raise UserInputError(f"{args.scene}: --write-scenes needs --seeds")
    name, params = parse_family(args.scene)
    seeds = parse_seeds(args.seeds)
    texts = {s: scene_yaml(name, params, s) for s in seeds}
    try:
        args.write_scenes.mkdir(parents=True, exist_ok=True)
        for s, text in texts.items():
            (args.write_scenes / f"{name}-s{s}_v1.yaml").write_text(text)
    except OSError as exc:
        raise UserInputError(f"--write-scenes {args.write_scenes}: not writable ({exc.strerror})") from None
    print(f"{len(texts)} scene files in {args.write_scenes}")
    return 0


def _trial_row(o: TrialOutcome) -> dict:
    m = o.metrics
    return {"collisions": m["anc"], "uav_uav": m["uav_uav"], "uav_obstacle": m["uav_obstacle"],
            "uav_static_obstacle": m["uav_static_obstacle"],
            "contacts": m["contacts"], "arrival_times": list(m["arrival_times"]), "time": m["time"],
            "jerk": m["jerk"], "jerk_3d": m["jerk_3d"], "jerk_xy": m["jerk_xy"],
            "success_rate": m["success_rate"], "anc": m["anc"], "min_separation": m["min_separation"],
            "path_length_ratio": m["path_length_ratio"],
            **{k: m[k] for k in ("lp3_fallbacks", "clipped_commands") if k in m}}


def _execute(specs: list[TrialSpec], cfg: BenchConfig,
             args: argparse.Namespace) -> Iterator[TrialOutcome]:
    """The trials' outcomes in order; once a stop is requested (runner.request_stop) no trial starts,
    the ones flying end at their next policy step with their logs closed (their outcomes marked
    interrupted), and the rest are not run."""
    from cacda_bench.eval.runner import STOP, _run_for_pool, worker_init

    jobs = [(s, cfg) for s in specs]
    if args.backend == "ray":
        yield from _execute_ray(jobs, args)
        return
    if args.workers == 1:
        for j in jobs:
            if STOP["flag"]:
                return
            yield _run_for_pool(j)
        return
    import multiprocessing as mp
    import os
    import signal

    from cacda_bench.eval.compiled import compile_kernels

    # the large kernels once, side by side, not in every worker
    compile_kernels({s.method for s in specs}, lambda: bool(STOP["flag"]))
    if STOP["flag"]:
        return
    pool = mp.get_context("fork").Pool(args.workers, initializer=worker_init, initargs=(os.getpid(),))
    try:
        pending = [pool.apply_async(_run_for_pool, (j,)) for j in jobs]
        done = 0
        for r in pending:
            while not r.ready() and not STOP["flag"]:
                r.wait(0.2)
                if args.progress_tick is not None:
                    args.progress_tick()
            if STOP["flag"]:
                break
            yield r.get()
            done += 1
        if STOP["flag"]:  # the workers end their trials cleanly; what had finished is kept
            for proc in list(getattr(pool, "_pool", [])):
                if proc.pid is not None and proc.is_alive():
                    os.kill(proc.pid, signal.SIGTERM)
            for r in pending[done:]:
                try:
                    o = r.get(timeout=60)
                except Exception:  # a worker that died, or a trial that did not end in time
                    continue
                yield o
        pool.close()
        pool.join()
    finally:  # after an error: workers that took SIGTERM as a stop request are killed outright
        for proc in list(getattr(pool, "_pool", [])):
            if proc.pid is not None and proc.is_alive():
                os.kill(proc.pid, signal.SIGKILL)
        pool.terminate()


def _execute_ray(jobs: list[tuple[TrialSpec, BenchConfig]],
                 args: argparse.Namespace) -> Iterator[TrialOutcome]:
    """_execute on Ray: on a stop, eval sets its stop board; trials flying end at their next policy step
    (their logs closed), trials not started return at once, and every outcome is collected."""
    from cacda_bench.eval.runner import HOST, STOP, StopBoard, _run_for_ray, request_stop

    try:
        import ray
    except ImportError:
        raise UserInputError(RAY_MISSING) from None
    import signal

    ray.init(address=args.address, ignore_reinit_error=True, log_to_driver=False)
    signal.signal(signal.SIGTERM, request_stop)  # ray.init's handler exits at once; eval stops cleanly
    board: Any = ray.remote(StopBoard).remote()  # typed loosely: Ray's stubs, where installed, differ
    remote = ray.remote(_run_for_ray)
    driver = (HOST, os.getpid())
    refs = [remote.remote(j, board, driver) for j in jobs]
    told = False
    for r in refs:
        while True:
            if STOP["flag"] and not told:
                ray.get(board.set.remote())
                told = True
            if ray.wait([r], timeout=0.2)[0]:
                break
            if args.progress_tick is not None:
                args.progress_tick()
        try:
            yield ray.get(r)
        except ray.exceptions.RayError:  # a worker lost while stopping: its trial is not kept
            if not STOP["flag"]:
                raise
    ray.kill(board)


if __name__ == "__main__":
    raise SystemExit(main())
