"""experiments/train/critic_fit.py: the run's critic scores each batch before a fit and again after it;
a fit of no epochs leaves the critic as it is (in sample = out of sample = the run's critic on every
batch); every fit starts from the run's critic on the same batches; the run is not touched; bad fits
and options that would start a new stage are refused by name, exit 2."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from cacda_bench.train.trainer import Trainer
from tests.tiny import load_experiment, tiny_config

RUN_OPTIONS = ["ppo-nc", "--envs", "2", "--t-max", "400"]


def _script() -> Any:
    return load_experiment("train/critic_fit.py")


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("critic") / "run"
    Trainer(tiny_config(), out).run()
    return out


def test_each_fit_scores_the_same_batches_from_the_runs_critic(run: Path, tmp_path: Path) -> None:
    before = (run / "checkpoint.pt").read_bytes()
    argv = [str(run), "--name", "tiny", "--batches", "3", "--fits", "1e-3:10", "1e-3:0", "--out",
            str(tmp_path), "--", *RUN_OPTIONS]
    assert _script().main(argv) == 0
    r = json.loads((tmp_path / "critic_fit_tiny.json").read_text())
    fit, none = r["fits"]
    assert (fit["epochs"], none["epochs"]) == (10, 0)
    # no epochs: the critic never changes, so it scores every batch alike before and after
    for b in none["batches"]:
        assert b["ev_in"] == b["ev_out"]
    # the first batch is scored by the run's critic whatever the fit
    assert fit["batches"][0]["ev_out"] == none["batches"][0]["ev_out"] == r["run_critic_ev_first_batch"]
    # a fit changes what the critic predicts on the batch it fitted
    assert fit["batches"][0]["ev_in"] != fit["batches"][0]["ev_out"]
    assert [b["ret_var"] for b in fit["batches"]] == [b["ret_var"] for b in none["batches"]]
    assert (run / "checkpoint.pt").read_bytes() == before  # the run is not touched
    assert "| 1e-3:10 (Table 2) |" in (tmp_path / "critic_fit_tiny.md").read_text()


@pytest.mark.parametrize("fit", ["abc", "0:10", "1e-3:-1", "nan:3", "inf:3", "1e-3"])
def test_a_bad_fit_is_refused_by_name(fit: str, run: Path, tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    argv = [str(run), "--name", "x", "--fits", fit, "--out", str(tmp_path), "--", *RUN_OPTIONS]
    assert _script().main(argv) == 2
    assert f"--fits {fit}: expected" in capsys.readouterr().err
    assert not (tmp_path / "critic_fit_x.json").exists()


def test_options_that_would_start_a_new_stage_are_refused(tmp_path: Path,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "run"
    Trainer(tiny_config(budget=1600), run).run(max_iterations=1)  # budget left: a new stage could start
    argv = [str(run), "--name", "x", "--out", str(tmp_path), "--", *RUN_OPTIONS, "--gae-lambda", "0.5"]
    assert _script().main(argv) == 2
    assert "make a new stage stage2_lam0.5: pass the run's own options (its stage is stage2)" in \
        capsys.readouterr().err
