"""Scene files (`scenes/<name>_v<version>.yaml`), validated against a schema whose errors name the
file, the line and the field.

Names carry a version: `scene2` resolves to the newest `scene2_v*.yaml`, `scene2_v1` to that file.
A change of behaviour is a new file with a new version; old versions stay loadable.

Schema, all positions in world metres, ENU (x east, y north, z up):

    name: str                 # the file is <name>_v<version>.yaml
    version: int
    description: str
    provenance: str           # what comes from the paper, what is reconstructed, and why
    vehicle: str              # an asset in assets/
    altitude: float > 0       # flight altitude, m (the height PID's setpoint)
    time_limit: float > 0     # s; UAVs not arrived by then are reported as not arrived
    uavs:                     # index = agent id
      - start: [x, y]
        goal: [x, y]
        yaw: float            # optional, deg ENU; default: towards the goal
    obstacles:                # static footprints extruded from the ground to `height`
      - {circle: {center: [x, y], radius: r}, height: h}
      - {polygon: [[x, y], ...], height: h}          # convex, counter-clockwise
    dynamic_obstacles:        # move from `start` towards `end` at `speed` from t = 0, then stop
      - {circle: {radius: r}, start: [x, y], end: [x, y], speed: v, height: h}

Checks beyond types: starts at least 2 R_s = 1 m apart (the paper's collision distance), and no
start or goal within R_s = 0.5 m of a static obstacle.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from cacda_bench.errors import UserInputError
from cacda_bench.model.geometry import Circle, Footprint, Polygon, is_convex_ccw
from cacda_bench.paths import scenes_dir

MIN_START_SEPARATION = 1.0  # m, 2 R_s (paper eq. 9)
MIN_OBSTACLE_CLEARANCE = 0.5  # m, R_s

__all__ = ["Circle", "DynamicObstacle", "Footprint", "Obstacle", "Polygon", "SceneSpec", "UavSpec",
           "available_scenes", "load_scene"]


@dataclass(frozen=True)
class UavSpec:
    start: tuple[float, float]  # m ENU
    goal: tuple[float, float]  # m ENU
    yaw: float  # rad ENU


@dataclass(frozen=True)
class Obstacle:
    shape: Footprint
    height: float  # m


@dataclass(frozen=True)
class DynamicObstacle:
    """Moves from start towards end at `speed` from t = 0 and stops at end."""

    shape: Footprint  # footprint relative to its own centre
    start: tuple[float, float]
    end: tuple[float, float]
    speed: float  # m/s
    height: float

    def position(self, t: float) -> np.ndarray:
        """Centre at time t (s), (2,) m ENU."""
        s, e = np.asarray(self.start), np.asarray(self.end)
        length = float(np.linalg.norm(e - s))
        if length == 0.0:
            return s.copy()
        return s + (e - s) * min(1.0, max(0.0, t) * self.speed / length)

    def velocity(self, t: float) -> np.ndarray:
        s, e = np.asarray(self.start), np.asarray(self.end)
        length = float(np.linalg.norm(e - s))
        if length == 0.0 or t * self.speed >= length:
            return np.zeros(2)
        return (e - s) / length * self.speed


@dataclass(frozen=True)
class SceneSpec:
    name: str
    version: int
    description: str
    provenance: str
    vehicle: str
    altitude: float
    time_limit: float
    uavs: tuple[UavSpec, ...]
    obstacles: tuple[Obstacle, ...] = ()
    dynamic_obstacles: tuple[DynamicObstacle, ...] = ()
    path: Path = field(default=Path("."))

    @property
    def n_uavs(self) -> int:
        return len(self.uavs)

    @property
    def id(self) -> str:
        return f"{self.name}_v{self.version}"


_FILE = re.compile(r"^(?P<name>[a-z0-9]+)_v(?P<version>\d+)$")
_FLOAT_12 = re.compile(r"^[-+]?(\.[0-9]+|[0-9]+(\.[0-9]*)?)([eE][-+]?[0-9]+)?$")
MAX_TIME_LIMIT = 3600.0  # s: a trial's longest time limit (an hour of flight; Table 4's scenes need < 60 s)
MAX_UAVS = 64  # per scene
MAX_EXTENT = 500.0  # m: every start, goal and obstacle within this of the origin


def _versions() -> dict[str, dict[int, Path]]:
    out: dict[str, dict[int, Path]] = {}
    for p in scenes_dir().glob("*.yaml"):
        m = _FILE.match(p.stem)
        if m:
            out.setdefault(m["name"], {})[int(m["version"])] = p
    return out


def available_scenes() -> list[str]:
    """Every versioned scene id, e.g. ['hover_v1', 'scene2_v1', ...]."""
    return sorted(f"{n}_v{v}" for n, vs in _versions().items() for v in vs)


def load_scene(name_or_path: str | Path) -> SceneSpec:
    """Load a scene by name (`scene2` = newest version), by id (`scene2_v1`) or by path."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml"):
        path = p
    else:
        versions = _versions()
        key = str(name_or_path)
        m = _FILE.match(key)
        if m and m["name"] in versions and int(m["version"]) in versions[m["name"]]:
            path = versions[m["name"]][int(m["version"])]
        elif key in versions:
            path = versions[key][max(versions[key])]
        else:
            known = ", ".join(sorted(versions)) + " (versions: " + ", ".join(available_scenes()) + ")"
            raise UserInputError(f"unknown scene {key!r}; available: {known}")
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise UserInputError(f"{path}: cannot read scene file ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise UserInputError(f"{path}: not UTF-8 text (byte {exc.start}: {exc.reason})") from None
    return scene_from_text(text, path)


def scene_from_text(text: str, path: Path, origin: str | None = None) -> SceneSpec:
    """A scene from its YAML text, checked as a file at `path` is (the name must match the path's
    stem); `origin` (e.g. a generated scene's family and seed) replaces the path in messages."""
    where = origin or path
    try:
        node = yaml.compose(text, Loader=_LOADER)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 1 if mark is not None else "?"
        raise UserInputError(f"{where}:{line}: not valid YAML ({getattr(exc, 'problem', exc)})") from None
    return _Validator(path).scene(node)


# libyaml's safe loader where PyYAML was built with it (the same YAML 1.1 resolution, ~10x faster)
_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _Validator:
    """Walks the YAML node tree so every error can name its line."""

    _TOP = {"name", "version", "description", "provenance", "vehicle", "altitude", "time_limit",
            "uavs", "obstacles", "dynamic_obstacles"}

    def __init__(self, path: Path):
        self.path = path

    def fail(self, node: Any, field: str, problem: str) -> UserInputError:
        line = node.start_mark.line + 1 if node is not None else 1
        return UserInputError(f"{self.path}:{line}: field {field!r}: {problem}")

    def mapping(self, node: Any, field: str, allowed: set[str], required: set[str]) -> dict[str, Any]:
        if not isinstance(node, yaml.MappingNode):
            raise self.fail(node, field, "expected a mapping")
        out: dict[str, Any] = {}
        for k, v in node.value:
            name = f"{field}.{k.value}" if field != "<top>" else k.value
            if k.value not in allowed:
                raise self.fail(k, name, f"unknown field; allowed: {', '.join(sorted(allowed))}")
            if k.value in out:  # YAML's mappings have unique keys; a second one must not win silently
                raise self.fail(k, name, "given twice")
            out[k.value] = v
        for key in sorted(required - set(out)):
            name = f"{field}.{key}" if field != "<top>" else key
            raise self.fail(node, name, "missing")
        return out

    def scalar(self, node: Any, field: str, kind: type) -> Any:
        if not isinstance(node, yaml.ScalarNode):
            raise self.fail(node, field, f"expected a {kind.__name__}")
        value = yaml.load(node.value, Loader=_LOADER) if not node.style else node.value
        if kind is float and isinstance(value, str) and not node.style and _FLOAT_12.match(value):
            value = float(value)  # YAML 1.2's float (1.0e12: PyYAML's 1.1 wants a sign on the exponent)
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, kind) or isinstance(value, bool):
            raise self.fail(node, field, f"expected a {kind.__name__}, got {node.value!r}")
        if isinstance(value, float) and not math.isfinite(value):
            raise self.fail(node, field, f"{value} is not finite")
        return value

    def positive(self, node: Any, field: str) -> float:
        v = self.scalar(node, field, float)
        if v <= 0.0:
            raise self.fail(node, field, f"must be > 0, got {v:g}")
        return float(v)

    def point(self, node: Any, field: str) -> tuple[float, float]:
        if not isinstance(node, yaml.SequenceNode) or len(node.value) != 2:
            raise self.fail(node, field, "expected [x, y] in metres")
        x, y = (self.scalar(n, f"{field}[{i}]", float) for i, n in enumerate(node.value))
        if math.hypot(x, y) > MAX_EXTENT:
            raise self.fail(node, field, f"[{x:g}, {y:g}] lies beyond the bench's world of {MAX_EXTENT:g} m "
                                         "about the origin")
        return (x, y)

    def sequence(self, node: Any, field: str) -> list[Any]:
        if not isinstance(node, yaml.SequenceNode):
            raise self.fail(node, field, "expected a list")
        return list(node.value)

    def footprint(self, node: Any, f: str, entry: dict[str, Any], centred: bool) -> Footprint:
        if ("circle" in entry) == ("polygon" in entry):
            raise self.fail(node, f, "needs exactly one of circle, polygon")
        if "circle" in entry:
            c = self.mapping(entry["circle"], f"{f}.circle", {"center", "radius"},
                             {"radius"} if centred else {"center", "radius"})
            center = (0.0, 0.0) if centred else self.point(c["center"], f"{f}.circle.center")
            return Circle(center, self.positive(c["radius"], f"{f}.circle.radius"))
        pts = self.sequence(entry["polygon"], f"{f}.polygon")
        verts = tuple(self.point(p, f"{f}.polygon[{i}]") for i, p in enumerate(pts))
        if not is_convex_ccw(verts):
            raise self.fail(entry["polygon"], f"{f}.polygon",
                            "must be a convex polygon with counter-clockwise vertices")
        poly = Polygon(verts)
        return poly.centered() if centred else poly

    def scene(self, root: Any) -> SceneSpec:
        top = self.mapping(root, "<top>", self._TOP, {"name", "version", "vehicle", "altitude",
                                                      "time_limit", "uavs"})
        name = self.scalar(top["name"], "name", str)
        version = self.scalar(top["version"], "version", int)
        if f"{name}_v{version}" != self.path.stem:
            raise self.fail(top["version"], "version",
                            f"name {name!r} version {version} must live in {name}_v{version}.yaml, "
                            f"not {self.path.name}")
        altitude = self.positive(top["altitude"], "altitude")
        time_limit = self.positive(top["time_limit"], "time_limit")
        if time_limit > MAX_TIME_LIMIT:
            raise self.fail(top["time_limit"], "time_limit",
                            f"{time_limit:g} s is beyond the bench's limit of {MAX_TIME_LIMIT:g} s")
        uav_nodes = self.sequence(top["uavs"], "uavs")
        if not uav_nodes:
            raise self.fail(top["uavs"], "uavs", "expected at least one UAV")
        if len(uav_nodes) > MAX_UAVS:
            raise self.fail(top["uavs"], "uavs", f"{len(uav_nodes)} UAVs; the bench flies at most {MAX_UAVS}")
        uavs: list[UavSpec] = []
        for i, un in enumerate(uav_nodes):
            f = f"uavs[{i}]"
            um = self.mapping(un, f, {"start", "goal", "yaw"}, {"start", "goal"})
            start = self.point(um["start"], f"{f}.start")
            goal = self.point(um["goal"], f"{f}.goal")
            if "yaw" in um:
                yaw = math.radians(self.scalar(um["yaw"], f"{f}.yaw", float))
            elif start != goal:
                yaw = math.atan2(goal[1] - start[1], goal[0] - start[0])
            else:
                yaw = 0.0
            for j, other in enumerate(uavs):
                if math.dist(start, other.start) < MIN_START_SEPARATION:
                    raise self.fail(um["start"], f"{f}.start",
                                    f"overlaps uavs[{j}].start (closer than {MIN_START_SEPARATION} m)")
            uavs.append(UavSpec(start, goal, yaw))
        obstacles = []
        for k, on in enumerate(self.sequence(top["obstacles"], "obstacles") if "obstacles" in top else []):
            f = f"obstacles[{k}]"
            o = self.mapping(on, f, {"circle", "polygon", "height"}, {"height"})
            obstacles.append(Obstacle(self.footprint(on, f, o, centred=False),
                                      self.positive(o["height"], f"{f}.height")))
        dyn = []
        for k, dn in enumerate(self.sequence(top["dynamic_obstacles"], "dynamic_obstacles")
                               if "dynamic_obstacles" in top else []):
            f = f"dynamic_obstacles[{k}]"
            o = self.mapping(dn, f, {"circle", "polygon", "height", "start", "end", "speed"},
                             {"height", "start", "end", "speed"})
            dyn.append(DynamicObstacle(self.footprint(dn, f, o, centred=True),
                                       self.point(o["start"], f"{f}.start"),
                                       self.point(o["end"], f"{f}.end"),
                                       self.positive(o["speed"], f"{f}.speed"),
                                       self.positive(o["height"], f"{f}.height")))
        if obstacles:  # every start and goal against every obstacle at once; the first miss in file order
            ends = np.array([[u.start, u.goal] for u in uavs], dtype=float).reshape(-1, 2)
            near = np.stack([ob.shape.distances(ends) for ob in obstacles], axis=1) < MIN_OBSTACLE_CLEARANCE
            if near.any():
                e, k = divmod(int(np.argmax(near.ravel())), len(obstacles))
                i, what = e // 2, ("start", "goal")[e % 2]
                umap = {key.value: v for key, v in uav_nodes[i].value}
                raise self.fail(umap[what], f"uavs[{i}].{what}",
                                f"lies within {MIN_OBSTACLE_CLEARANCE} m of obstacles[{k}]")
        from cacda_bench.model.vehicle import available_vehicles

        vehicle = self.scalar(top["vehicle"], "vehicle", str)
        if vehicle not in available_vehicles():
            raise self.fail(top["vehicle"], "vehicle",
                            f"unknown vehicle {vehicle!r}; available: {', '.join(available_vehicles())}")
        return SceneSpec(
            name=name,
            version=version,
            description=self.scalar(top["description"], "description", str) if "description" in top else "",
            provenance=self.scalar(top["provenance"], "provenance", str) if "provenance" in top else "",
            vehicle=vehicle,
            altitude=altitude,
            time_limit=time_limit,
            uavs=tuple(uavs),
            obstacles=tuple(obstacles),
            dynamic_obstacles=tuple(dyn),
            path=self.path,
        )
