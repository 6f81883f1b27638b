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
            "jerk_xy": _stat([r.get("jerk_xy", float("nan")) for r in rows]),
            "success_rate": float(np.mean([r["success_rate"] for r in rows])) if rows else float("nan"),
            "trials": rows,
        }
    return out


def table_md(res: dict[str, Any]) -> str:
    lines = [f"# {res['scene']}: {res['trials']} trials per method, seed {res['seed']}"
             + (" (PARTIAL: interrupted)" if res.get("partial") else ""), "",
             "| Method | ANC | Time (s) | Jerk (m/s³) | success rate | horizontal jerk (m/s³) |",
             "|---|---|---|---|---|---|"]
    for m, r in res["methods"].items():
        cell = [f"{r[k]['mean']:.2f} ({r[k]['std']:.2f})" for k in ("anc", "time", "jerk")]
        xy = r.get("jerk_xy", {"mean": float("nan"), "std": float("nan")})
        lines.append(f"| {m} | {' | '.join(cell)} | {r['success_rate']:.2f} "
                     f"| {xy['mean']:.2f} ({xy['std']:.2f}) |")
    sf = res.get("scene_file")
    if sf:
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
    """Fig. 7-style: trajectories coloured by time, collisions circled, dynamic obstacle path."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle as CirclePatch
    from matplotlib.patches import Polygon as PolyPatch

    from cacda_bench.model.geometry import Circle

    fig, ax = plt.subplots(figsize=(6, 6))
    for o in scene.obstacles:
        patch = CirclePatch(o.shape.center, o.shape.radius) if isinstance(o.shape, Circle) \
            else PolyPatch(np.asarray(o.shape.vertices), closed=True)
        patch.set_color("0.2")
        ax.add_patch(patch)
    t = np.arange(len(tracks)) / hz
    sc = None
    for i in range(tracks.shape[1]):
        sc = ax.scatter(tracks[:, i, 0], tracks[:, i, 1], c=t, s=2, cmap="viridis")
        ax.plot(*scene.uavs[i].goal, "kx")
    if dyn.size:
        for k in range(dyn.shape[1]):
            ax.scatter(dyn[:, k, 0], dyn[:, k, 1], c=t, s=2, cmap="Greys")
    for e in events:
        if e["kind"] in ("uav_uav", "uav_obstacle"):
            k = min(len(tracks) - 1, round(e["time"] * hz))
            ax.add_patch(CirclePatch(tracks[k, e["uav"]], 0.6, fill=False, color="tab:orange", lw=2))
    if sc is not None:
        fig.colorbar(sc, ax=ax, label="time (s)")
    ax.set_aspect("equal")
    ax.set_title(f"{scene.id}: {method}")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
