"""experiments/table5/spread.py: a flight's summary agrees with eval's own figures (arrivals, ANC as its
UAV-UAV and UAV-obstacle parts); actors of an unknown method, missing files and a file of another method
are refused by name, exit 2, before anything is flown or written."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from tests.tiny import load_experiment

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "experiments" / "table5" / "scene2" / "results.json"
POLICY = ROOT / "experiments" / "train" / "ppo-nc-lrv" / "selected.pt"


def _script() -> Any:
    return load_experiment("table5/spread.py")


@pytest.mark.parametrize("method", ["cacda-crl", "cacda-drl", "ppo-nc"])
def test_the_summary_agrees_with_evals_figures(method: str) -> None:
    results = json.loads(RESULTS.read_text())
    s = _script().summary(results, method)
    assert s["arrived_uavs"] / s["uavs"] == pytest.approx(results["methods"][method]["success_rate"])
    assert s["uav_uav"] + s["uav_obstacle"] == pytest.approx(s["anc"])
    assert s["anc"] == results["methods"][method]["anc"]["mean"]


@pytest.mark.parametrize("actor, message", [
    ("orca=x.pt", "expected METHOD=FILE with METHOD one of"),
    ("ppo-nc=missing.pt", "no such policy file"),
    (f"cacda-crl={POLICY}", "the file holds a ppo-nc policy"),
])
def test_bad_actors_are_refused_by_name(actor: str, message: str, tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    assert _script().main(["--actors", actor, "--out", str(tmp_path / "out")]) == 2
    assert f"--actors {actor}: {message}" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()
