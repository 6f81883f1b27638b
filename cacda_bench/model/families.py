"""Seeded scene families: procedural layouts beyond scenes 1-3, each a valid scene file.

`generate(name, params, seed)` builds the scene's YAML text and reads it with the bench's own
loader, so a generated scene passes every check a hand-written one does, and `scene_yaml` gives
the file to keep (`python -m cacda_bench.eval family:... --seeds N --write-scenes DIR`). The same
(family, parameters, seed) gives the same bytes on any machine: every draw comes from numpy's PCG64
seeded with (STREAM, the family's number, seed), and every number is written rounded to 0.1 mm.

Families (`python -m cacda_bench.eval --families` lists their parameters):

    swap      n UAVs on a circle, each bound for the antipodal point, start angles jittered
    pillars   a swap through random circular pillars near the centre
    crossing  two to four flows of parallel lanes crossing at the centre
    polygons  a swap through a field of random convex polygons

Every family takes `movers` (K moving cylinders, r 0.5 m, on straight lines across the field at
`mover_speed`, starting outside the UAVs' circle). Placement: obstacles stay 1 m clear of every
start and goal and 0.5 m clear of each other; a layout that cannot be placed in ATTEMPTS draws is
refused naming the family, the seed and what did not fit.

Kept apart from training: STREAM is this module's own; nothing in `cacda_bench.train` or its model
selection imports this module or draws from STREAM (an import contract in `pyproject.toml` keeps the
bench from importing the trainer; `tests/test_families.py` checks the trainer does not import this),
so evaluation seeds are disjoint from every draw the trainer makes by construction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cacda_bench.errors import UserInputError
from cacda_bench.model.scene import SceneSpec, scene_from_text

STREAM = 0x5CE7E5  # the families' own random stream
ATTEMPTS = 500  # draws per obstacle before a layout is refused
CLEAR_GOAL = 1.0  # m, obstacle to any start or goal
CLEAR_OBST = 0.5  # m, between obstacles


@dataclass(frozen=True)
class Param:
    default: float
    lo: float
    hi: float
    integer: bool
    help: str


def _common(movers: int = 0) -> dict[str, Param]:
    return {"movers": Param(movers, 0, 8, True, "moving cylinders (r 0.5 m) crossing the field"),
            "mover_speed": Param(1.0, 0.1, 3.0, False, "their speed, m/s")}


FAMILIES: dict[str, tuple[str, dict[str, Param]]] = {
    "swap": ("n UAVs on a circle swap to the antipodes", {
        "n": Param(6, 2, 64, True, "UAVs"),
        "radius": Param(6.0, 2.0, 100.0, False, "circle radius, m"),
        "jitter": Param(5.0, 0.0, 30.0, False, "start-angle jitter, degrees, at most 30 % of the angle "
                        "between neighbours (0: exactly symmetric)"),
        **_common()}),
    "pillars": ("a swap through random circular pillars near the centre", {
        "n": Param(6, 2, 64, True, "UAVs"),
        "radius": Param(6.0, 3.0, 100.0, False, "circle radius, m"),
        "pillars": Param(4, 0, 40, True, "pillars"),
        "pillar_r": Param(0.6, 0.2, 2.0, False, "largest pillar radius, m (each drawn in [0.5, 1] of it)"),
        **_common()}),
    "crossing": ("flows of parallel lanes crossing at the centre", {
        "flows": Param(2, 2, 4, True, "flows, evenly turned"),
        "per_flow": Param(3, 1, 16, True, "UAVs (lanes) per flow"),
        "spacing": Param(3.0, 1.0, 10.0, False, "lane spacing, m"),
        "length": Param(16.0, 6.0, 200.0, False, "start-to-goal length, m (longer where the flows' "
                        "starts would come within 1 m)"),
        **_common(movers=1)}),
    "polygons": ("a swap through a field of random convex polygons", {
        "n": Param(6, 2, 64, True, "UAVs"),
        "radius": Param(7.0, 3.0, 100.0, False, "circle radius, m"),
        "count": Param(6, 0, 40, True, "polygons"),
        "size": Param(1.0, 0.3, 3.0, False, "largest polygon circumradius, m"),
        **_common()}),
}


def describe() -> str:
    """The families and their parameters, as `eval --families` prints them."""
    lines = []
    for name, (doc, params) in FAMILIES.items():
        lines.append(f"{name}: {doc}")
        for k, p in params.items():
            rng = f"{int(p.lo)}-{int(p.hi)}" if p.integer else f"{p.lo:g}-{p.hi:g}"
            default = int(p.default) if p.integer else p.default
            lines.append(f"    {k}={default}  ({p.help}; {rng})")
    return "\n".join(lines)


def parse(spec: str) -> tuple[str, dict[str, float]]:
    """`family:NAME[:key=value,...]` (the prefix optional) as (name, all parameters with defaults),
    refused naming the family, the parameter or the value."""
    body = spec.removeprefix("family:")
    name, _, rest = body.partition(":")
    if name not in FAMILIES:
        raise UserInputError(f"{spec}: unknown family {name!r}; choose from {', '.join(FAMILIES)}")
    params = FAMILIES[name][1]
    out = {k: float(p.default) for k, p in params.items()}
    for item in (x for x in rest.split(",") if x):
        k, sep, v = item.partition("=")
        if not sep or k not in params:
            raise UserInputError(f"{spec}: {item!r}: expected key=value with key one of {', '.join(params)}")
        p = params[k]
        try:
            value = float(v)
        except ValueError:
            raise UserInputError(f"{spec}: {k}={v!r} is not a number") from None
        if not (math.isfinite(value) and p.lo <= value <= p.hi) or (p.integer and value != int(value)):
            kind = "a whole number" if p.integer else "a number"
            raise UserInputError(f"{spec}: {k}={v} must be {kind} in [{p.lo:g}, {p.hi:g}]")
        out[k] = value
    return name, out


def parse_seeds(text: str) -> list[int]:
    """`A-B`, `N` or comma lists of them, e.g. `0-99` or `3,7,10-12`; refused if empty or malformed."""
    seeds: list[int] = []
    for part in (x.strip() for x in text.split(",") if x.strip()):
        a, sep, b = part.partition("-")
        try:
            lo, hi = (int(a), int(b)) if sep else (int(a), int(a))
        except ValueError:
            raise UserInputError(f"--seeds {text}: {part!r} is not N or A-B with whole numbers") from None
        if lo < 0 or hi < lo:
            raise UserInputError(f"--seeds {text}: {part!r} is an empty or negative range")
        seeds.extend(range(lo, hi + 1))
    if not seeds:
        raise UserInputError(f"--seeds {text!r}: no seeds")
    if len(set(seeds)) != len(seeds):
        raise UserInputError(f"--seeds {text}: a seed is given more than once")
    return seeds


def label(name: str, params: dict[str, float]) -> str:
    """The family's spec with only the parameters that differ from its defaults, canonical order."""
    defaults = FAMILIES[name][1]
    diff = [f"{k}={_num(v, defaults[k].integer)}" for k, v in params.items() if v != defaults[k].default]
    return f"family:{name}" + (":" + ",".join(diff) if diff else "")


def _num(v: float, integer: bool) -> str:
    return str(int(v)) if integer else f"{v:g}"


# ------------------------------------------------------------------------------------ building
class _Layout:
    def __init__(self, family: str, seed: int):
        self.family, self.seed = family, seed
        self.rng = np.random.default_rng([STREAM, list(FAMILIES).index(family), seed])
        self.uavs: list[tuple[np.ndarray, np.ndarray]] = []
        self.obstacles: list[tuple[str, Any]] = []  # ("circle", (c, r)) or ("polygon", vertices)
        self.movers: list[tuple[np.ndarray, np.ndarray, float]] = []
        self.discs: list[tuple[np.ndarray, float]] = []  # each obstacle's enclosing disc

    def refuse(self, what: str) -> UserInputError:
        return UserInputError(f"family {self.family} seed {self.seed}: cannot place {what} within "
                              f"{ATTEMPTS} draws (clear of every start and goal by {CLEAR_GOAL} m); "
                              f"fewer or smaller obstacles, or a larger radius, will fit")

    def ends(self) -> np.ndarray:
        return np.array([p for u in self.uavs for p in u]).reshape(-1, 2)

    def fits(self, centre: np.ndarray, r: float) -> bool:
        """A disc of radius r at `centre` clear of every start and goal and of the obstacles so far (each
        by its enclosing disc)."""
        if np.min(np.hypot(*(self.ends() - centre).T)) < r + CLEAR_GOAL:
            return False
        return all(math.hypot(c[0] - centre[0], c[1] - centre[1]) >= r + ro + CLEAR_OBST
                   for c, ro in self.discs)

    def place(self, kind: str, shape: Any, centre: np.ndarray, r: float) -> None:
        self.obstacles.append((kind, shape))
        self.discs.append((centre, r))

    def circle_swap(self, n: int, radius: float, jitter_deg: float) -> None:
        a = np.linspace(0, 2 * math.pi, n, endpoint=False) + self.rng.uniform(0, 2 * math.pi)
        jit = min(math.radians(jitter_deg), 0.3 * 2 * math.pi / n)  # at most 30 % of the neighbours' angle
        a = a + self.rng.uniform(-1.0, 1.0, n) * jit
        for t in a:
            p = radius * np.array([math.cos(t), math.sin(t)])
            self.uavs.append((p, -p))

    def add_movers(self, k: int, speed: float, reach: float) -> None:
        for _ in range(k):
            a = self.rng.uniform(0, 2 * math.pi)
            d = np.array([math.cos(a), math.sin(a)])
            side = np.array([-d[1], d[0]]) * self.rng.uniform(-reach / 3, reach / 3)
            self.movers.append((-(reach + 3.0) * d + side, (reach + 3.0) * d + side, speed))

    def yaml(self, name: str) -> str:
        longest = max(float(np.hypot(*(g - s))) for s, g in self.uavs)
        f = _fmt
        lines = [f"name: {name}", "version: 1",
                 f"description: generated by cacda_bench.model.families ({self.family}, seed {self.seed})",
                 "provenance: procedural (cacda_bench/model/families.py); not a scene of the paper",
                 "vehicle: iris", "altitude: 2.0",
                 f"time_limit: {min(3600.0, max(60.0, round(4.0 * longest, 1)))}", "uavs:"]
        lines += [f"  - {{start: [{f(s[0])}, {f(s[1])}], goal: [{f(g[0])}, {f(g[1])}]}}"
                  for s, g in self.uavs]
        lines.append("obstacles:" + ("" if self.obstacles else " []"))
        for kind, o in self.obstacles:
            if kind == "circle":
                lines.append(f"  - {{circle: {{center: [{f(o[0][0])}, {f(o[0][1])}], radius: {f(o[1])}}}, "
                             "height: 3.0}")
            else:
                pts = ", ".join(f"[{f(x)}, {f(y)}]" for x, y in o)
                lines.append(f"  - {{polygon: [{pts}], height: 3.0}}")
        lines.append("dynamic_obstacles:" + ("" if self.movers else " []"))
        for s, e, v in self.movers:
            lines.append(f"  - {{circle: {{radius: 0.5}}, start: [{f(s[0])}, {f(s[1])}], "
                         f"end: [{f(e[0])}, {f(e[1])}], speed: {f(v)}, height: 3.0}}")
        return "\n".join(lines) + "\n"


def _fmt(v: float) -> str:
    return f"{round(float(v), 4) + 0.0:.4f}"


def _pillars(lay: _Layout, count: int, r_max: float, reach: float) -> None:
    for k in range(count):
        for _ in range(ATTEMPTS):
            r = float(lay.rng.uniform(0.5, 1.0)) * r_max
            c = lay.rng.uniform(-reach, reach, 2)
            if np.hypot(*c) <= reach and lay.fits(c, r):
                lay.place("circle", (c, r), c, r)
                break
        else:
            raise lay.refuse(f"pillar {k + 1} of {count}")


def _polygons(lay: _Layout, count: int, size: float, reach: float) -> None:
    for k in range(count):
        for _ in range(ATTEMPTS):
            r = float(lay.rng.uniform(0.4, 1.0)) * size
            c = lay.rng.uniform(-reach, reach, 2)
            m = int(lay.rng.integers(3, 8))
            # vertices on a circle, evenly spaced within ±15 % of a step: strictly convex, counter-clockwise
            step = 2 * math.pi / m
            ang = lay.rng.uniform(0, 2 * math.pi) + (np.arange(m) + lay.rng.uniform(-0.15, 0.15, m)) * step
            verts = np.round(c + r * np.c_[np.cos(ang), np.sin(ang)], 4)
            if np.hypot(*c) <= reach and lay.fits(c, r):
                lay.place("polygon", verts, c, r)
                break
        else:
            raise lay.refuse(f"polygon {k + 1} of {count}")


def build_text(name: str, params: dict[str, float], seed: int) -> tuple[str, str]:
    """(scene name, YAML text) of the family's layout for `seed`."""
    p = params
    lay = _Layout(name, seed)
    if name in ("swap", "pillars", "polygons"):
        radius = p["radius"]
        lay.circle_swap(int(p["n"]), radius, p.get("jitter", 5.0))
        if name == "pillars":
            _pillars(lay, int(p["pillars"]), p["pillar_r"], 0.6 * radius)
        elif name == "polygons":
            _polygons(lay, int(p["count"]), p["size"], 0.7 * radius)
        reach = radius
    elif name == "crossing":
        turn = lay.rng.uniform(0, 2 * math.pi)
        k = int(p["per_flow"])
        # far enough out that neighbouring flows' starts (and goals) stay 1 m apart
        gap = math.pi / p["flows"]
        half = max(p["length"] / 2, ((k - 1) * p["spacing"] / 2 + 1.5) / math.tan(gap / 2))
        for f in range(int(p["flows"])):
            a = turn + f * math.pi / p["flows"]
            d, side = np.array([math.cos(a), math.sin(a)]), np.array([-math.sin(a), math.cos(a)])
            for lane in range(k):
                off = (lane - (k - 1) / 2) * p["spacing"]
                along = float(lay.rng.uniform(-0.3, 0.3))
                lay.uavs.append((-(half + along) * d + off * side, (half + along) * d + off * side))
        reach = half
    else:
        raise UserInputError(f"unknown family {name!r}; choose from {', '.join(FAMILIES)}")
    lay.add_movers(int(p["movers"]), p["mover_speed"], reach)
    scene_name = f"{name}-s{seed}"
    return scene_name, lay.yaml(scene_name)


def generate(name: str, params: dict[str, float], seed: int) -> SceneSpec:
    """The family's scene for `seed`, read back by the bench's loader (its path names the family)."""
    scene_name, text = build_text(name, params, seed)
    try:
        return scene_from_text(text, Path(f"{scene_name}_v1.yaml"),
                               origin=f"{label(name, params)} seed {seed}")
    except UserInputError as exc:  # a layout the loader refuses (e.g. UAV starts too close): say which
        raise UserInputError(f"family {name} seed {seed}: the generated layout is not a valid scene: {exc}") \
            from None


def scene_yaml(name: str, params: dict[str, float], seed: int) -> str:
    """The scene file of the family's layout for `seed` (what `generate` reads)."""
    return build_text(name, params, seed)[1]
