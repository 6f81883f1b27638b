"""results.json / results.md (Table 5's layout) / trajectory figures, and `--check` files.

Check file format (YAML or JSON): per method, per metric, a `min` and/or `max`:

    methods:
      nh-orca:
        anc: {max: 0.5}            # mean ANC over the trials
        success_rate: {min: 0.95}  # mean over trials
        time: {min: 10.0, max: 30.0}
        jerk: {max: 10.0}

Metrics: anc, time, jerk (means over trials), success_rate. A method in the file but not in the
results is an error; results outside a band are listed and make the command exit 1.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from cacda_bench.errors import UserInputError

CHECK_METRICS = ("anc", "time", "jerk", "success_rate")


def _stat(values: list[float]) -> dict[str, float]:
    v = np.array([x for x in values if math.isfinite(x)], dtype=float)
    if v.size == 0:
        return {"mean": float("nan"), "std": float("nan")}
    return {"mean": float(v.mean()), "std": float(v.std())}


def summarize(scene: str, trials: int, seed: int, per_method: dict[str, list[dict]],
              partial: bool) -> dict[str, Any]:
    out: dict[str, Any] = {"scene": scene, "trials": trials, "seed": seed, "partial": partial,
                           "methods": {}}
    for method, rows in per_method.items():
        out["methods"][method] = {
            "anc": _stat([r["anc"] for r in rows]),
            "time": _stat([r["time"] for r in rows]),
            "jerk": _stat([r["jerk"] for r in rows]),
            "jerk_3d": _stat([r.get("jerk_3d", float("nan")) for r in rows]),
            "jerk_xy": _stat([r.get("jerk_xy", float("nan")) for r in rows]),
            "success_rate": float(np.mean([r["success_rate"] for r in rows])) if rows else float("nan"),
            "trials": rows,
        }
        for k in ("lp3_fallbacks", "clipped_commands"):  # an ORCA planner's record, summed over trials
            if rows and all(k in r for r in rows):
                out["methods"][method][k] = int(sum(r[k] for r in rows))
    return out


def family_aggregates(per_method: dict[str, list[dict]], label: str, worst: int = 5) -> dict[str, Any]:
    """Per method over a family's scenes: ANC and its split, arrival rate, mean arrival time, minimum
    separation (the smallest and the median of the trials'), and the `worst` scenes (most collisions,
    then fewest arrivals) with their seeds and the command that flies one again."""
    out: dict[str, Any] = {}
    for m, rows in per_method.items():
        if not rows:
            continue
        order = sorted(rows, key=lambda r: (-r["anc"], r["success_rate"], r["seed"]))
        sep = [r["min_separation"] for r in rows if math.isfinite(r["min_separation"])]
        out[m] = {
            "scenes": len(rows),
            "anc": float(np.mean([r["anc"] for r in rows])),
            "uav_uav": float(np.mean([r["uav_uav"] for r in rows])),
            "uav_obstacle": float(np.mean([r["uav_obstacle"] for r in rows])),
            "arrival_rate": float(np.mean([r["success_rate"] for r in rows])),
            "time": _stat([r["time"] for r in rows])["mean"],
            "min_separation": {"min": float(min(sep)) if sep else float("nan"),
                               "median": float(np.median(sep)) if sep else float("nan")},
            "worst": [{"seed": r["seed"], "anc": r["anc"], "success_rate": r["success_rate"],
                       "replay": f"python -m cacda_bench.eval {label} --seeds {r['seed']} --methods {m}"}
                      for r in order[:worst] if r["anc"] > 0 or r["success_rate"] < 1.0],
        }
    return out


def table_md(res: dict[str, Any]) -> str:
    lines = [f"# {res['scene']}: {res['trials']} trials per method, seed {res['seed']}"
             + (" (PARTIAL: interrupted)" if res.get("partial") else ""), "",
             "| Method | ANC | Time (s) | Jerk (m/s³) | success rate | 3-D jerk, 10 Hz "
             "| horizontal jerk, 10 Hz |",
             "|---|---|---|---|---|---|---|"]
    for m, r in res["methods"].items():
        cell = [f"{r[k]['mean']:.2f} ({r[k]['std']:.2f})" for k in ("anc", "time", "jerk")]
        nan = {"mean": float("nan"), "std": float("nan")}
        d3, xy = r.get("jerk_3d", nan), r.get("jerk_xy", nan)
        lines.append(f"| {m} | {' | '.join(cell)} | {r['success_rate']:.2f} "
                     f"| {d3['mean']:.2f} ({d3['std']:.2f}) | {xy['mean']:.2f} ({xy['std']:.2f}) |")
    agg = res.get("aggregates")
    if agg:
        lines += ["", f"## Over the family ({res['family']['label']}, seeds {res['family']['seeds']})", "",
                  "| Method | scenes | ANC (UAV-UAV + UAV-obstacle) | arrived | time (s) "
                  "| min separation: min / median (m) | worst seeds |", "|---|---|---|---|---|---|---|"]
        for m, a in agg.items():
            worst = ", ".join(str(w["seed"]) for w in a["worst"]) or "–"
            sep = a["min_separation"]
            split = f"{a['anc']:.2f} ({a['uav_uav']:.2f} + {a['uav_obstacle']:.2f})"
            lines.append(f"| {m} | {a['scenes']} | {split} "
                         f"| {100 * a['arrival_rate']:.0f} % | {a['time']:.2f} | {sep['min']:.2f} / "
                         f"{sep['median']:.2f} | {worst} |")
    sf = res.get("scene_file")
    if sf and "family" in sf:
        lines += ["", f"Scenes: `{sf['family']}`, seeds {sf['seeds']} (regenerated bit for bit from these)"]
    elif sf:
        lines += ["", f"Scene file: `{sf['path']}` (sha256 {sf['sha256'][:16]}…)"]
    pol = res.get("policies") or {}
    if pol:
        lines.append("")
    for m, info in pol.items():
        sel = info.get("selected") or {}
        state = "training finished" if info.get("finished") else (
            f"training unfinished: {info['stage_samples']:,} of its stage's {info['stage_budget']:,} samples"
            if info.get("stage_budget") and info.get("stage_samples") is not None
            else "training state not recorded")
        how = (f" (by train.select on {'+'.join(sel.get('scenes', []))})"
               if sel.get("by") == "train.select" else "")
        it = sel.get("iteration", info.get("iteration"))
        lines.append(f"- {m}: `{info['path']}` (sha256 {info['sha256'][:12]}), {info['samples']:,} "
                     f"samples, selected iteration {it}{how}; {state}")
    return "\n".join(lines) + "\n"


def load_check(path: Path) -> dict[str, dict[str, dict[str, float]]]:
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise UserInputError(f"{path}: cannot read check file ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise UserInputError(f"{path}: not UTF-8 text (byte {exc.start}: {exc.reason})") from None
    except yaml.YAMLError as exc:
        raise UserInputError(f"{path}: not valid YAML/JSON ({exc})") from None
    if not isinstance(data, dict) or not isinstance(data.get("methods"), dict):
        raise UserInputError(f"{path}: expected a mapping with a 'methods' mapping")
    out: dict[str, dict[str, dict[str, float]]] = {}
    for m, metrics in data["methods"].items():
        if not isinstance(metrics, dict):
            raise UserInputError(f"{path}: methods.{m}: expected a mapping of metrics")
        out[m] = {}
        for k, band in metrics.items():
            if k not in CHECK_METRICS:
                raise UserInputError(f"{path}: methods.{m}.{k}: unknown metric; use one of "
                                     f"{', '.join(CHECK_METRICS)}")
            if not isinstance(band, dict) or not band or set(band) - {"min", "max"}:
                raise UserInputError(f"{path}: methods.{m}.{k}: expected {{min: x}} and/or {{max: y}}")
            for b, v in band.items():
                if not isinstance(v, int | float) or isinstance(v, bool) or not math.isfinite(v):
                    raise UserInputError(f"{path}: methods.{m}.{k}.{b}: {v!r} is not a number")
            out[m][k] = {b: float(v) for b, v in band.items()}
    return out


def apply_check(res: dict[str, Any], bands: dict[str, dict[str, dict[str, float]]]) -> list[str]:
    failures = []
    for m, metrics in bands.items():
        if m not in res["methods"]:
            failures.append(f"{m}: not evaluated")
            continue
        for k, band in metrics.items():
            r = res["methods"][m][k]
            v = r if isinstance(r, float) else r["mean"]
            if not math.isfinite(v) or ("min" in band and v < band["min"]) or \
                    ("max" in band and v > band["max"]):
                failures.append(f"{m}.{k} = {v:.4g} outside [{band.get('min', '-inf')}, "
                                f"{band.get('max', 'inf')}]")
    return failures


def _strict(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _strict(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_strict(v) for v in obj]
    if isinstance(obj, np.generic):
        return _strict(obj.item())
    return obj


def write_json(path: Path, obj: Any) -> None:
    """Strict JSON (RFC 8259, what orjson and JavaScript's JSON.parse read): a number that is not
    finite (NaN: a metric undefined for the trial, e.g. the time of a trial where no UAV arrived) is
    written as null; `read_results` reads it back as NaN."""
    path.write_text(json.dumps(_strict(obj), indent=2, allow_nan=False) + "\n")


def _nan(obj: Any) -> Any:
    if obj is None:
        return float("nan")
    if isinstance(obj, dict):
        return {k: _nan(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_nan(v) for v in obj]
    return obj


def read_results(path: Path) -> dict[str, Any]:
    """A results.json with its metrics' nulls (write_json's non-finite numbers) read as NaN; files
    written before strict JSON (bare NaN) read the same."""
    res = json.loads(Path(path).read_text())
    res["methods"] = {m: _nan(r) for m, r in res.get("methods", {}).items()}
    return dict(res)


def trajectory_figure(path: Path, scene: Any, method: str, tracks: np.ndarray, dyn: np.ndarray,
                      events: list[dict], hz: float = 10.0) -> None:
    """Fig. 7 as a reader needs it: each UAV's track coloured by time from its numbered start marker
    to its goal (x), static obstacles grey, the moving obstacle drawn as its body every 5 s (labelled
    with the time) over its dashed path, and every collision circled (UAV-UAV orange, UAV-obstacle
    red), with a legend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle as CirclePatch
    from matplotlib.patches import Polygon as PolyPatch

    from cacda_bench.model.geometry import Circle

    fig, ax = plt.subplots(figsize=(6.6, 6))
    for o in scene.obstacles:
        patch = CirclePatch(o.shape.center, o.shape.radius) if isinstance(o.shape, Circle) \
            else PolyPatch(np.asarray(o.shape.vertices), closed=True)
        patch.set_color("0.35")
        ax.add_patch(patch)
    t = np.arange(len(tracks)) / hz
    sc = None
    for i in range(tracks.shape[1]):
        sc = ax.scatter(tracks[:, i, 0], tracks[:, i, 1], c=t, s=2, cmap="viridis", vmin=0,
                        vmax=float(t[-1]) if len(t) else 1.0)
        sx, sy = scene.uavs[i].start
        ax.plot(sx, sy, "o", ms=9, mfc="white", mec="k")
        ax.text(sx, sy, str(i), ha="center", va="center", fontsize=7)
        ax.plot(*scene.uavs[i].goal, "kx", ms=7)
    for k, d in enumerate(scene.dynamic_obstacles):
        if not dyn.size:
            break
        ax.plot(dyn[:, k, 0], dyn[:, k, 1], "--", color="tab:purple", lw=1)
        r = d.shape.radius if isinstance(d.shape, Circle) else \
            float(np.max(np.hypot(*np.asarray(d.shape.vertices).T)))
        for j in range(0, len(dyn), round(5 * hz)):
            ax.add_patch(CirclePatch(dyn[j, k], r, color="tab:purple", alpha=0.25))
            ax.text(dyn[j, k, 0], dyn[j, k, 1], f"{j / hz:.0f}s", ha="center", va="center", fontsize=6)
    colours = {"uav_uav": "tab:orange", "uav_obstacle": "tab:red"}
    for e in events:
        if e["kind"] in colours:
            k = min(len(tracks) - 1, round(e["time"] * hz))
            ax.add_patch(CirclePatch(tracks[k, e["uav"]], 0.6, fill=False, color=colours[e["kind"]], lw=2))
    if sc is not None:
        fig.colorbar(sc, ax=ax, label="time (s)")
    handles = [Line2D([], [], marker="o", ls="", mfc="white", mec="k", label="start (UAV number)"),
               Line2D([], [], marker="x", ls="", color="k", label="goal"),
               Line2D([], [], marker="o", ls="", mfc="none", mec="tab:orange", mew=2, ms=10,
                      label="UAV-UAV collision"),
               Line2D([], [], marker="o", ls="", mfc="none", mec="tab:red", mew=2, ms=10,
                      label="UAV-obstacle collision")]
    if scene.dynamic_obstacles:
        handles.append(Line2D([], [], marker="o", ls="--", color="tab:purple", alpha=0.6,
                              label="moving obstacle (every 5 s)"))
    if scene.obstacles:
        handles.append(Line2D([], [], marker="s", ls="", color="0.35", label="static obstacle"))
    ax.legend(handles=handles, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=3, fontsize=7,
              frameon=False)
    n_col = sum(e["kind"] in colours for e in events)
    ax.set_aspect("equal")
    ax.set_title(f"{scene.id}: {method} ({n_col} collision{'s' if n_col != 1 else ''})")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
