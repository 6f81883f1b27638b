"""Scene files: every shipped scene builds; schema errors name file, line and field."""

from __future__ import annotations

from pathlib import Path

import pytest

from cacda_bench.errors import UserInputError
from cacda_bench.model.scene import available_scenes, load_scene
from cacda_bench.sim.world import Sim

GOOD = """name: t
version: 1
vehicle: iris
altitude: 2.0
uavs:
  - start: [0.0, 0.0]
    goal: [1.0, 0.0]
"""


@pytest.mark.parametrize("name", available_scenes())
def test_every_scene_builds(name: str) -> None:
    s = load_scene(name)
    sim = Sim(s)
    assert sim.model.nu == 4 * s.n_uavs
    assert sim.positions()[:, 2] == pytest.approx(s.altitude)


@pytest.mark.parametrize(("text", "line", "field"), [
    (GOOD.replace("altitude: 2.0", "altitude: -1"), 4, "altitude"),
    (GOOD.replace("goal: [1.0, 0.0]", "goal: [1.0]"), 7, "uavs[0].goal"),
    (GOOD.replace("start: [0.0, 0.0]", "start: [a, 0.0]"), 6, "uavs[0].start[0]"),
    (GOOD + "color: red\n", 1, "color"),
    (GOOD.replace("name: t", "name: other"), 1, "name"),
    (GOOD.replace("    goal: [1.0, 0.0]\n", "    goal: [1.0, 0.0]\n    speed: 3\n"), 6, "uavs[0].speed"),
])
def test_schema_errors_name_file_line_and_field(tmp_path: Path, text: str, line: int, field: str) -> None:
    f = tmp_path / "t.yaml"
    f.write_text(text)
    with pytest.raises(UserInputError) as exc:
        load_scene(f)
    msg = str(exc.value)
    assert msg.startswith(f"{f}:{line}: field {field!r}"), msg


def test_invalid_yaml(tmp_path: Path) -> None:
    f = tmp_path / "t.yaml"
    f.write_text("name: t\nuavs: [\n")
    with pytest.raises(UserInputError, match=f"{f}:\\d+: not valid YAML"):
        load_scene(f)


def test_bad_timing_is_refused() -> None:
    from cacda_bench.sim.timing import Timing

    with pytest.raises(UserInputError, match="offboard stream"):
        Sim("hover", timing=Timing(offboard_hz=20.0))
