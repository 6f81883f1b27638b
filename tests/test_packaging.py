"""A non-editable `pip install .` carries the assets, scenes, shipped actors and the trainer's measured
models inside the package, and flies all four methods as the checkout does."""

from __future__ import annotations

import subprocess
import sys
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
needs_tree = pytest.mark.skipif(not (ROOT / "pyproject.toml").is_file(), reason="needs the source tree")


def _wheel(out: Path) -> Path:
    pytest.importorskip("hatchling")
    subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation",
                    "-q", "-w", str(out), str(ROOT)], check=True)
    (wheel,) = out.glob("cacda_bench-*.whl")
    return wheel


@needs_tree
def test_wheel_ships_assets_scenes_actors_and_measured_models(tmp_path: Path) -> None:
    names = set(zipfile.ZipFile(_wheel(tmp_path)).namelist())
    for asset in ("iris", "f450"):
        for f in (f"{asset}.xml", "airframe.params", "README.md"):
            assert f"cacda_bench/_data/assets/{asset}/{f}" in names
    assert "cacda_bench/_data/scenes/hover_v1.yaml" in names
    assert "cacda_bench/_data/assets/ust05lx/ust05lx.xml" in names
    assert "cacda_bench/py.typed" in names
    for m in ("cacda-crl", "cacda-drl", "ppo-nc"):
        assert f"cacda_bench/policies/shipped/{m}.pt" in names
    assert "cacda_bench/policies/shipped/SHA256SUMS" in names
    assert "cacda_bench/record/foxglove_layout.json" in names
    assert {"cacda_bench/train/measured/lag.json", "cacda_bench/train/measured/visibility.json"} <= names
    assert not any(n.startswith("experiments/") or "/experiments/" in n for n in names)


@needs_tree
@pytest.mark.slow
def test_an_installed_wheel_flies_every_method_as_the_checkout(tmp_path: Path) -> None:
    """The wheel in a fresh venv (the dependencies from this environment), eval run from another folder:
    results.json is the same bytes as the checkout's."""
    wheel = _wheel(tmp_path / "dist")
    env_dir = tmp_path / "venv"
    venv.create(env_dir, system_site_packages=True, with_pip=True)
    py = env_dir / "bin" / "python"
    subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", str(wheel)], check=True)
    where = subprocess.run([str(py), "-c", "import cacda_bench; print(cacda_bench.__file__)"], cwd=tmp_path,
                           capture_output=True, text=True, check=True).stdout.strip()
    assert where.startswith(str(env_dir)), where  # the wheel's copy, not the checkout's
    args = ["-m", "cacda_bench.eval", "scene1", "--trials", "1", "--workers", "1", "--quiet"]
    subprocess.run([str(py), *args, "--out", str(tmp_path / "wheel")], cwd=tmp_path, check=True)
    subprocess.run([sys.executable, *args, "--out", str(tmp_path / "checkout")], cwd=ROOT, check=True)
    wheel_res, checkout_res = (tmp_path / d / "results.json" for d in ("wheel", "checkout"))
    assert wheel_res.read_bytes() == checkout_res.read_bytes()
