"""experiments/train/average.py: the written actor is the element-wise mean of the run's last N snapshots'
actors, with the last snapshot's record (its samples: no training beyond it) and the iterations named; it
loads as a bench policy and flies in selection_noise beside the snapshots; too few snapshots are refused
by name, exit 2, nothing written."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest
import torch

from cacda_bench.policies.files import read_checkpoint
from cacda_bench.policies.learned import load_policy
from cacda_bench.train.trainer import SNAPSHOTS, Trainer
from tests.tiny import load_experiment, tiny_config


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("average") / "run"
    Trainer(tiny_config(budget=1200, eval_every=1, snapshots=True), out).run()
    return out


def test_the_average_is_the_mean_of_the_last_snapshots_actors(run: Path, tmp_path: Path) -> None:
    snaps = sorted((run / SNAPSHOTS).glob("iter*.pt"))
    assert len(snaps) >= 2
    out = tmp_path / "avg.pt"
    assert load_experiment("train/average.py").main([str(run), "--last", "2", "--out", str(out)]) == 0
    a, b, avg = read_checkpoint(snaps[-2]), read_checkpoint(snaps[-1]), read_checkpoint(out)
    for k in b["actor"]:
        assert torch.allclose(avg["actor"][k], (a["actor"][k] + b["actor"][k]) / 2, atol=1e-7)
    assert not all(torch.equal(a["actor"][k], b["actor"][k]) for k in b["actor"])  # an average of two
    assert avg["averaged"]["iterations"] == [a["iteration"], b["iteration"]]
    assert avg["samples"] == b["samples"] and avg["selected"]["samples"] == b["samples"]
    assert avg["stage"] == b["stage"] and avg["network"] == b["network"]
    ck, _ = load_policy(out, "ppo-nc")  # the bench reads it as any shipped file
    assert ck["selected"]["averaged_from"] == a["iteration"]


@pytest.mark.parametrize("last, message", [("1", "an average needs at least 2 snapshots"),
                                           ("999", "snapshots holds")])
def test_too_few_snapshots_are_refused_by_name(run: Path, tmp_path: Path, last: str, message: str,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "avg.pt"
    assert load_experiment("train/average.py").main([str(run), "--last", last, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"error: --last {last}: " in err and message in err
    assert not out.exists()


def test_selection_noise_flies_given_files_beside_the_iterations(run: Path, tmp_path: Path) -> None:
    its = sorted(int(p.stem[4:]) for p in (run / SNAPSHOTS).glob("iter*.pt"))
    avg = tmp_path / "avg.pt"
    assert load_experiment("train/average.py").main([str(run), "--last", "2", "--out", str(avg)]) == 0
    argv = [str(run), "--iterations", str(its[0]), "--files", str(avg), "--repeats", "2", "--name", "f",
            "--out", str(tmp_path), "--", "--scenes", "stage2", "--sampled", "1", "--max-steps", "40"]
    assert load_experiment("train/selection_noise.py").main(argv) == 0
    rows: list[dict[str, Any]] = json.loads((tmp_path / "selection_noise_f.json").read_text())["rows"]
    files = sorted(r["file"] for r in rows)
    assert str(avg) in files and f"snapshots/iter{its[0]:05d}.pt" in files
    assert f"`{avg}`" in (tmp_path / "selection_noise_f.md").read_text()
