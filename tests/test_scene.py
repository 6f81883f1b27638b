"""Scene files: the paper's tables, every scene builds and steps, schema errors name file/line/field."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cacda_bench.errors import UserInputError
from cacda_bench.model.scene import available_scenes, load_scene
from cacda_bench.sim.world import Sim

GOOD = """name: t
version: 1
vehicle: iris
altitude: 2.0
time_limit: 30.0
uavs:
  - start: [0.0, 0.0]
    goal: [4.0, 0.0]
  - start: [0.0, 3.0]
    goal: [4.0, 3.0]
obstacles:
  - {circle: {center: [2.0, 1.5], radius: 0.5}, height: 3.0}
"""

TABLE4 = {  # (start, goal) per UAV, m
    "scene1": [((6.0, 0.0), (-6.0, 0.0)), ((3.0, 5.2), (-3.0, -5.2)), ((-3.0, 5.2), (3.0, -5.2)),
               ((-6.0, 0.0), (6.0, 0.0)), ((-3.0, -5.2), (3.0, 5.2)), ((3.0, -5.2), (-3.0, 5.2))],
    "scene2": [((-8.0, 5.0), (8.0, 5.0)), ((-8.0, 0.0), (8.0, 0.0)), ((-8.0, -5.0), (8.0, -5.0)),
               ((-5.0, -8.0), (-5.0, 8.0)), ((0.0, -8.0), (0.0, 8.0)), ((5.0, -8.0), (5.0, 8.0))],
    "scene3": [((-16.5, 12.5), (16.5, -2.5)), ((-16.5, 7.5), (16.5, -7.5)), ((-16.5, 2.5), (16.5, -12.5)),
               ((-16.5, -2.5), (16.5, 12.5)), ((-16.5, -7.5), (16.5, 7.5)), ((-16.5, -12.5), (16.5, 2.5))],
}
TABLE3 = [((18.0, 0.0), (-15.0, 0.0)), ((15.6, 9.0), (-13.0, -7.5)), ((9.0, 15.6), (-7.5, -13.0)),
          ((0.0, 18.0), (0.0, -15.0)), ((-9.0, 15.6), (7.5, -13.0)), ((-15.6, 9.0), (13.0, -7.5)),
          ((-18.0, 0.0), (15.0, 0.0)), ((-15.6, -9.0), (13.0, 7.5)), ((-9.0, -15.6), (7.5, 13.0)),
          ((0.0, -18.0), (0.0, 15.0)), ((9.0, -15.6), (-7.5, 13.0)), ((15.6, -9.0), (-13.0, 7.5))]


@pytest.mark.parametrize("name", list(TABLE4))
def test_table4_starts_and_goals(name: str) -> None:
    s = load_scene(name)
    assert [(u.start, u.goal) for u in s.uavs] == TABLE4[name]


@pytest.mark.parametrize("name", ["stage1", "stage2"])
def test_table3_starts_and_goals(name: str) -> None:
    s = load_scene(name)
    assert [(u.start, u.goal) for u in s.uavs] == TABLE3


def test_scene_contents_match_the_paper() -> None:
    assert not load_scene("scene1").obstacles and not load_scene("stage1").obstacles
    s2, s3 = load_scene("scene2"), load_scene("scene3")
    assert len(s2.obstacles) > 0 and len(s2.dynamic_obstacles) == 1
    assert s2.dynamic_obstacles[0].speed == 1.0 and s3.dynamic_obstacles[0].speed == 1.0
    assert len(load_scene("stage2").obstacles) > 0


def test_scene3_holds_shapes_training_never_shows() -> None:
    """Stage 2 has discs and squares only; scene 3 has triangles and other non-square polygons."""
    def polygon_sides(name: str) -> set[int]:
        return {len(o.shape.vertices) for o in load_scene(name).obstacles
                if hasattr(o.shape, "vertices")}
    assert polygon_sides("stage2") <= {4}
    assert {3, 5, 6} <= polygon_sides("scene3")


@pytest.mark.parametrize("name", ["scene2", "scene3"])
def test_dynamic_obstacle_path_crosses_every_uav_path(name: str) -> None:
    s = load_scene(name)
    dyn = s.dynamic_obstacles[0]
    a, b = np.array(dyn.start), np.array(dyn.end)

    def cross(p, q, r, t):
        def orient(x, y, z):
            return np.sign((y[0] - x[0]) * (z[1] - x[1]) - (y[1] - x[1]) * (z[0] - x[0]))
        return orient(p, q, r) != orient(p, q, t) and orient(r, t, p) != orient(r, t, q)

    for u in s.uavs:
        assert cross(a, b, np.array(u.start), np.array(u.goal)), u


def test_starts_and_goals_keep_clear_of_obstacles() -> None:
    for name in ("scene2", "scene3", "stage2"):
        s = load_scene(name)
        for u in s.uavs:
            for p in (u.start, u.goal):
                assert min(o.shape.distance(np.array(p)) for o in s.obstacles) >= 1.5, (name, p)


@pytest.mark.parametrize("name", available_scenes())
def test_every_scene_builds_and_steps_without_warnings(name: str) -> None:
    s = load_scene(name)
    sim = Sim(s)
    assert sim.model.nu == 4 * s.n_uavs
    sim.advance(250)
    assert sim.positions()[:, 2] == pytest.approx(s.altitude, abs=0.05)
    assert all(w == 0 for w in sim.data.warning.number)


def test_names_resolve_to_the_newest_version() -> None:
    assert load_scene("scene2").id == "scene2_v1"
    assert load_scene("scene2_v1").id == "scene2_v1"
    with pytest.raises(UserInputError, match="unknown scene 'scene2_v9'"):
        load_scene("scene2_v9")


def _bad(tmp_path: Path, text: str) -> str:
    f = tmp_path / "t_v1.yaml"
    f.write_text(text)
    with pytest.raises(UserInputError) as exc:
        load_scene(f)
    return str(exc.value).replace(str(f), "F")


@pytest.mark.parametrize(("text", "expected"), [
    (GOOD.replace("altitude: 2.0", "altitude: -1"), "F:4: field 'altitude': must be > 0"),
    (GOOD.replace("time_limit: 30.0\n", ""), "F:1: field 'time_limit': missing"),
    (GOOD.replace("goal: [4.0, 0.0]", "goal: [4.0]"), "F:8: field 'uavs[0].goal'"),
    (GOOD.replace("start: [0.0, 0.0]", "start: [a, 0.0]"), "F:7: field 'uavs[0].start[0]': expected a float"),
    (GOOD + "color: red\n", "F:13: field 'color': unknown field"),
    (GOOD.replace("version: 1", "version: 2"), "F:2: field 'version'"),
    (GOOD.replace("start: [0.0, 3.0]", "start: [0.5, 0.3]"), "F:9: field 'uavs[1].start': overlaps uavs[0]"),
    (GOOD.replace("goal: [4.0, 3.0]", "goal: [2.2, 1.6]"), "F:10: field 'uavs[1].goal': lies within 0.5 m"),
    (GOOD.replace("radius: 0.5", "radius: -0.5"), "F:12: field 'obstacles[0].circle.radius': must be > 0"),
    (GOOD.replace("{circle: {center: [2.0, 1.5], radius: 0.5}, height: 3.0}",
                  "{polygon: [[0, 0], [0, 1], [1, 0]], height: 3.0}"),
     "field 'obstacles[0].polygon': must be a convex polygon with counter-clockwise vertices"),
])
def test_schema_errors_name_file_line_and_field(tmp_path: Path, text: str, expected: str) -> None:
    assert expected in _bad(tmp_path, text)


def test_good_scene_loads(tmp_path: Path) -> None:
    f = tmp_path / "t_v1.yaml"
    f.write_text(GOOD)
    s = load_scene(f)
    assert s.n_uavs == 2 and s.time_limit == 30.0 and len(s.obstacles) == 1


def test_invalid_yaml(tmp_path: Path) -> None:
    f = tmp_path / "t_v1.yaml"
    f.write_text("name: t\nuavs: [\n")
    with pytest.raises(UserInputError, match=f"{f}:\\d+: not valid YAML"):
        load_scene(f)


def test_bad_timing_is_refused() -> None:
    from cacda_bench.sim.timing import Timing

    with pytest.raises(UserInputError, match="offboard stream"):
        Sim("hover", timing=Timing(offboard_hz=20.0))
