"""experiments/table5/spread.py: a flight's summary agrees with eval's own figures (arrivals, ANC as its
UAV-UAV and UAV-obstacle parts); actors of an unknown method, missing files and a file of another method
are refused by name, exit 2, before anything is flown or written."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest

from cacda_bench.eval.report import read_results
from tests.tiny import load_experiment

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "experiments" / "table5" / "scene2" / "results.json"
POLICY = ROOT / "cacda_bench" / "policies" / "shipped" / "ppo-nc.pt"  # a PPO-NC actor that stays in the tree
SCENES = ("scene1", "scene2", "scene3")


def _script() -> Any:
    return load_experiment("table5/spread.py")


@pytest.mark.parametrize("method", ["cacda-crl", "cacda-drl", "ppo-nc"])
def test_the_summary_agrees_with_evals_figures(method: str) -> None:
    results = read_results(RESULTS)  # strict JSON: an arrival that never happened is null, read as NaN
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


def _row(method: str, iteration: int, anc: tuple[float, ...], arrived: tuple[float, ...],
         time: tuple[float, ...]) -> dict[str, Any]:
    return {"method": method, "iteration": iteration, "samples": iteration * 8000,
            "scenes": {s: {"anc": a, "success_rate": r, "time": t}
                       for s, a, r, t in zip(SCENES, anc, arrived, time, strict=True)}}


def test_a_methods_mean_is_over_its_actors_and_the_targets_are_judged_on_it() -> None:
    paper_time = 15.02  # Table 5's CRL scene 1
    rows = [_row("cacda-crl", 1, (0.0, 0.0, 1.0), (1.0, 1.0, 0.9), (paper_time, 30.0, 40.0)),
            _row("cacda-crl", 2, (0.0, 2.0, 0.0), (1.0, 0.8, 1.0), (paper_time * 1.2, 30.0, 40.0)),
            _row("cacda-drl", 3, (1.0, 1.0, 1.0), (0.5, 0.5, 0.5), (20.0, 20.0, 20.0)),
            _row("ppo-nc", 4, (2.0, 0.5, 3.0), (0.5, 0.5, 0.5), (20.0, 20.0, 20.0)),
            _row("ppo-nc", 5, (0.0, 0.5, 3.0), (0.5, 0.5, 0.5), (20.0, 20.0, 20.0))]
    avg, targets = _script().means(rows)
    crl = avg["cacda-crl"]["scenes"]
    assert avg["cacda-crl"]["actors"] == ["1", "2"] and avg["cacda-drl"]["actors"] == ["3"]
    assert crl["scene2"]["anc"] == 1.0 and crl["scene2"]["anc_se"] == pytest.approx(1.0)
    assert crl["scene1"]["time"] == pytest.approx(paper_time * 1.1)
    assert avg["cacda-drl"]["scenes"]["scene1"]["anc_se"] is None  # one actor: no spread to show
    # ANC 0 / every UAV arriving only where every actor has it; time judged on the mean time
    assert [targets[s]["crl_zero_anc"] for s in SCENES] == [True, False, False]
    assert [targets[s]["crl_all_arrive"] for s in SCENES] == [True, False, False]
    assert targets["scene1"]["crl_time_within_15pct"] and targets["scene1"]["crl_time_vs_paper"] == \
        pytest.approx(0.1)
    # PPO-NC's mean ANC against the others' means: 1.0 ties DRL's (met), 0.5 below both, 3.0 above
    assert [targets[s]["ppo_nc_most_collisions"] for s in SCENES] == [True, False, True]


def _committed_copy(script: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A copy of a PPO-NC actor as a table's committed `actors/ppo-nc-iter865.pt`, with the tables' root at
    `tmp_path` (the tests build their files: no run's actor is tracked)."""
    monkeypatch.setattr(script, "HERE", tmp_path)
    committed = tmp_path / "spread" / "actors" / "ppo-nc-iter865.pt"
    committed.parent.mkdir(parents=True)
    committed.write_bytes(POLICY.read_bytes() + b"\0")  # other bytes than POLICY's
    return committed


def test_an_actor_already_in_a_tables_actors_folder_is_linked_others_copied(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    script = _script()
    committed = _committed_copy(script, tmp_path, monkeypatch)
    (tmp_path / "out" / "actors").mkdir(parents=True)
    linked, copied = tmp_path / "out" / "actors" / "a.pt", tmp_path / "out" / "actors" / "b.pt"
    script.keep(committed, linked)
    script.keep(POLICY, copied)
    assert linked.is_symlink() and linked.resolve() == committed.resolve()
    assert not copied.is_symlink() and copied.read_bytes() == POLICY.read_bytes()
    script.keep(POLICY, linked)  # a link is replaced, never written through
    assert not linked.is_symlink() and committed.read_bytes() != POLICY.read_bytes()


def test_an_averaged_actor_is_named_by_its_snapshots_and_its_copy_read_back(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    script = _script()
    ck = {"selected": {"iteration": 1120}, "averaged": {"iterations": [925, 930, 1120]}}
    assert script.actor_name(ck) == "avg 925-1120"
    assert script.actor_name({"selected": {"iteration": 945}}) == "945"
    copy = _committed_copy(script, tmp_path, monkeypatch)
    assert script.parse_actor(str(copy)) == ("ppo-nc", copy)
    with pytest.raises(script.UserInputError, match="no such policy file"):
        script.parse_actor("cacda-crl-avg925-1120.pt")  # the method read from the name, the file missing
