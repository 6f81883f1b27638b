"""A non-editable `pip install .` carries the assets and scenes inside the package."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.skipif(not (ROOT / "pyproject.toml").is_file(), reason="needs the source tree")
def test_wheel_ships_assets_and_scenes(tmp_path: Path) -> None:
    pytest.importorskip("hatchling")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                    "-q", "-w", str(tmp_path), str(ROOT)], check=True)
    (wheel,) = tmp_path.glob("cacda_bench-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for asset in ("iris", "f450"):
        for f in (f"{asset}.xml", "airframe.params", "README.md"):
            assert f"cacda_bench/_data/assets/{asset}/{f}" in names
    assert "cacda_bench/_data/scenes/hover_v1.yaml" in names
    assert "cacda_bench/_data/assets/ust05lx/ust05lx.xml" in names
    assert "cacda_bench/py.typed" in names
