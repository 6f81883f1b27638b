"""A non-editable `pip install .` carries the assets, scenes, shipped actors and the trainer's measured
models inside the package, and flies all four methods as the checkout does."""

from __future__ import annotations

import os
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


# eval's side-by-side compile (eval/compiled.py) from the installed copy's cold cache, then a scene-2 bench's
# first step in another process and what numba's cache gave it for each kernel
COMPILE = "from cacda_bench.eval.compiled import compile_kernels\ncompile_kernels(['nh-orca'], lambda: False)"
BENCH = """
from cacda_bench.px4 import cascade
from cacda_bench.sensors import raycast
from cacda_bench.eval.runner import make_policy, _dyn_velocities
from cacda_bench.policies import orca
from cacda_bench.sim.bench import Bench
b = Bench("scene2"); b.reset(0); b.sim.advance(1)
s = b.sim
make_policy("nh-orca", b).act(s.positions()[:, :2], s.yaws(), s.velocities()[:, :2], s.body_rates()[:, 2],
                              ~b.arrived, s.dynamic_positions(), _dyn_velocities(b))
for k in (cascade.step, raycast.cast_rings, orca.nh_orca_effective):
    print(k.__name__, sum(k.stats.cache_hits.values()), sum(k.stats.cache_misses.values()))
"""


@needs_tree
@pytest.mark.slow
def test_an_installed_wheel_flies_every_method_as_the_checkout(tmp_path: Path) -> None:
    """The wheel in a fresh venv (the dependencies from this environment), run from another folder: the
    kernels eval compiles before its workers, from the installed copy's cold cache, are the ones every
    scene's bench then loads; eval's results.json is the same bytes as the checkout's."""
    wheel = _wheel(tmp_path / "dist")
    env_dir = tmp_path / "venv"
    venv.create(env_dir, system_site_packages=True, with_pip=True)
    py = env_dir / "bin" / "python"
    subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", str(wheel)], check=True)
    where = subprocess.run([str(py), "-c", "import cacda_bench; print(cacda_bench.__file__)"], cwd=tmp_path,
                           capture_output=True, text=True, check=True).stdout.strip()
    assert where.startswith(str(env_dir)), where  # the wheel's copy, not the checkout's
    # numba caches beside the installed copy
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    subprocess.run([str(py), "-c", COMPILE], cwd=tmp_path, env=env, check=True, timeout=600)
    got = subprocess.run([str(py), "-c", BENCH], cwd=tmp_path, env=env, check=True, timeout=600,
                         capture_output=True, text=True).stdout.split()
    # each kernel: loaded from the cache, never compiled (no miss)
    assert got == ["step", "1", "0", "cast_rings", "1", "0", "nh_orca_effective", "1", "0"]
    args = ["-m", "cacda_bench.eval", "scene1", "--trials", "1", "--workers", "1", "--quiet"]
    subprocess.run([str(py), *args, "--out", str(tmp_path / "wheel")], cwd=tmp_path, env=env, check=True)
    subprocess.run([sys.executable, *args, "--out", str(tmp_path / "checkout")], cwd=ROOT, check=True)
    wheel_res, checkout_res = (tmp_path / d / "results.json" for d in ("wheel", "checkout"))
    assert wheel_res.read_bytes() == checkout_res.read_bytes()
