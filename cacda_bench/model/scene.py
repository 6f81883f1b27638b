"""Scene files (`scenes/<name>.yaml`): validated against a schema whose errors name the file, the
line and the field.

Schema (version 1), all positions in world metres, ENU (x east, y north, z up):

    name: str               # must equal the file name
    version: int            # bumped whenever behaviour changes
    description: str
    provenance: str         # what comes from the paper, what is reconstructed, and why
    vehicle: str            # an asset in assets/
    altitude: float > 0     # flight altitude, m (the height PID's setpoint)
    uavs:                   # one entry per UAV, index = agent id
      - start: [x, y]
        goal: [x, y]
        yaw: float          # optional, deg ENU (from east, counter-clockwise); default: towards goal
    obstacles: []           # footprints extruded to a height (the sensing issue fills these in)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from cacda_bench.errors import UserInputError
from cacda_bench.paths import scenes_dir


@dataclass(frozen=True)
class UavSpec:
    start: tuple[float, float]  # m ENU
    goal: tuple[float, float]  # m ENU
    yaw: float  # rad ENU


@dataclass(frozen=True)
class SceneSpec:
    name: str
    version: int
    description: str
    provenance: str
    vehicle: str
    altitude: float
    uavs: tuple[UavSpec, ...]
    path: Path

    @property
    def n_uavs(self) -> int:
        return len(self.uavs)


def available_scenes() -> list[str]:
    return sorted(p.stem for p in scenes_dir().glob("*.yaml"))


def load_scene(name_or_path: str | Path) -> SceneSpec:
    """Load a scene by name (from `scenes/`) or by path."""
    p = Path(name_or_path)
    if p.suffix in (".yaml", ".yml"):
        path = p
    else:
        path = scenes_dir() / f"{name_or_path}.yaml"
        if not path.is_file():
            raise UserInputError(
                f"unknown scene {str(name_or_path)!r}; available: {', '.join(available_scenes())}")
    try:
        text = path.read_text()
    except OSError as exc:
        raise UserInputError(f"{path}: cannot read scene file ({exc.strerror})") from None
    try:
        node = yaml.compose(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line = mark.line + 1 if mark is not None else "?"
        raise UserInputError(f"{path}:{line}: not valid YAML ({getattr(exc, 'problem', exc)})") from None
    return _Validator(path).scene(node)


class _Validator:
    """Walks the YAML node tree so every error can name its line."""

    _TOP = {"name", "version", "description", "provenance", "vehicle", "altitude", "uavs",
            "obstacles"}

    def __init__(self, path: Path):
        self.path = path

    def fail(self, node: Any, field: str, problem: str) -> UserInputError:
        line = node.start_mark.line + 1 if node is not None else 1
        return UserInputError(f"{self.path}:{line}: field {field!r}: {problem}")

    def mapping(self, node: Any, field: str) -> dict[str, Any]:
        if not isinstance(node, yaml.MappingNode):
            raise self.fail(node, field, "expected a mapping")
        out: dict[str, Any] = {}
        for k, v in node.value:
            out[k.value] = v
        return out

    def scalar(self, node: Any, field: str, kind: type) -> Any:
        if not isinstance(node, yaml.ScalarNode):
            raise self.fail(node, field, f"expected a {kind.__name__}")
        value = yaml.safe_load(node.value) if node.style is None else node.value
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if not isinstance(value, kind) or isinstance(value, bool):
            raise self.fail(node, field, f"expected a {kind.__name__}, got {node.value!r}")
        if isinstance(value, float) and not math.isfinite(value):
            raise self.fail(node, field, f"{value} is not finite")
        return value

    def point(self, node: Any, field: str) -> tuple[float, float]:
        if not isinstance(node, yaml.SequenceNode) or len(node.value) != 2:
            raise self.fail(node, field, "expected [x, y] in metres")
        x, y = (self.scalar(n, f"{field}[{i}]", float) for i, n in enumerate(node.value))
        return (x, y)

    def scene(self, root: Any) -> SceneSpec:
        top = self.mapping(root, "<top>")
        for key in top:
            if key not in self._TOP:
                raise self.fail(root, key, f"unknown field; allowed: {', '.join(sorted(self._TOP))}")
        for key in ("name", "version", "vehicle", "altitude", "uavs"):
            if key not in top:
                raise self.fail(root, key, "missing")
        name = self.scalar(top["name"], "name", str)
        if name != self.path.stem:
            raise self.fail(top["name"], "name", f"{name!r} differs from the file name {self.path.stem!r}")
        version = self.scalar(top["version"], "version", int)
        altitude = self.scalar(top["altitude"], "altitude", float)
        if altitude <= 0.0:
            raise self.fail(top["altitude"], "altitude", "must be > 0 m")
        uav_nodes = top["uavs"]
        if not isinstance(uav_nodes, yaml.SequenceNode) or not uav_nodes.value:
            raise self.fail(uav_nodes, "uavs", "expected a non-empty list")
        uavs = []
        for i, un in enumerate(uav_nodes.value):
            f = f"uavs[{i}]"
            u = self.mapping(un, f)
            for key in u:
                if key not in ("start", "goal", "yaw"):
                    raise self.fail(un, f"{f}.{key}", "unknown field; allowed: start, goal, yaw")
            if "start" not in u or "goal" not in u:
                raise self.fail(un, f, "needs start and goal")
            start = self.point(u["start"], f"{f}.start")
            goal = self.point(u["goal"], f"{f}.goal")
            if "yaw" in u:
                yaw = math.radians(self.scalar(u["yaw"], f"{f}.yaw", float))
            elif start != goal:
                yaw = math.atan2(goal[1] - start[1], goal[0] - start[0])
            else:
                yaw = 0.0
            uavs.append(UavSpec(start, goal, yaw))
        if "obstacles" in top and not (isinstance(top["obstacles"], yaml.SequenceNode)
                                       and not top["obstacles"].value):
            raise self.fail(top["obstacles"], "obstacles", "obstacles are not supported by schema v1 yet")
        return SceneSpec(
            name=name,
            version=version,
            description=self.scalar(top["description"], "description", str) if "description" in top else "",
            provenance=self.scalar(top["provenance"], "provenance", str) if "provenance" in top else "",
            vehicle=self.scalar(top["vehicle"], "vehicle", str),
            altitude=altitude,
            uavs=tuple(uavs),
            path=self.path,
        )
