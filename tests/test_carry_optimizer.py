"""`python -m cacda_bench.train ... --resume --carry-optimizer`: the new stage that a resume with another
setting starts goes on with the stage before's KL coefficient β and Adam moments (recorded as
StagePlan.carry); without it the stage begins with Table 2's β0 and fresh moments, as every stage before;
stages recorded before the option read as not carried; the flag without a new stage to apply to is
refused by name."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest
import torch

from cacda_bench.policies.files import read_checkpoint
from cacda_bench.train.__main__ import main as train_main
from cacda_bench.train.ppo import PPOConfig
from cacda_bench.train.trainer import CHECKPOINT, Trainer
from cacda_bench.train.trainer import loop as trainer_loop
from tests.tiny import tiny_config

BETA = 7.0  # the first stage's β as its checkpoint records it (set, so that it differs from β0)


def _tiny(lam: float, budget: int, carry: bool = False) -> Any:
    return tiny_config(budget=budget, carry_optimizer=carry, lam=lam)


def _first_stage(out: Path) -> dict[str, Any]:
    Trainer(_tiny(0.95, 800), out).run()
    path = out / CHECKPOINT
    ck = read_checkpoint(path)
    ck["beta"] = BETA
    torch.save(ck, path)
    return ck


def _first_update_of_new_stage(out: Path, carry: bool, monkeypatch: pytest.MonkeyPatch) -> dict[str, Any]:
    """β and the optimizers' states that the new stage's first update is given."""
    t = Trainer(_tiny(0.5, 1600, carry), out)
    t.load(out / CHECKPOINT)
    seen: list[dict[str, Any]] = []
    real = trainer_loop.update

    def spy(model: Any, opt_pi: torch.optim.Optimizer, opt_v: torch.optim.Optimizer, batch: Any,
            beta: float, *args: Any, **kw: Any) -> Any:
        seen.append(copy.deepcopy({"beta": beta, "opt_pi": opt_pi.state_dict(), "opt_v": opt_v.state_dict()}))
        return real(model, opt_pi, opt_v, batch, beta, *args, **kw)

    monkeypatch.setattr(trainer_loop, "update", spy)
    t.run(max_iterations=1)
    assert t.stages[t.stage_idx].name == "stage2_lam0.5"
    return seen[0]


def _states_equal(a: dict[str, Any], b: dict[str, Any]) -> bool:
    if a["state"].keys() != b["state"].keys():
        return False
    return all(torch.equal(torch.as_tensor(a["state"][k][n]), torch.as_tensor(b["state"][k][n]))
               for k in a["state"] for n in a["state"][k])


def test_a_carried_stage_begins_with_the_stage_befores_beta_and_adam_moments(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "run"
    ck = _first_stage(out)
    first = _first_update_of_new_stage(out, True, monkeypatch)
    assert first["beta"] == BETA
    assert ck["opt_pi"]["state"] and _states_equal(first["opt_pi"], ck["opt_pi"])
    assert _states_equal(first["opt_v"], ck["opt_v"])
    stages = read_checkpoint(out / CHECKPOINT)["config"]["stages"]
    assert [(s["name"], s["carry"]) for s in stages] == [("stage2", False), ("stage2_lam0.5", True)]


def test_without_the_flag_the_new_stage_begins_with_beta0_and_fresh_moments(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "run"
    _first_stage(out)
    first = _first_update_of_new_stage(out, False, monkeypatch)
    assert first["beta"] == PPOConfig().beta0
    assert not first["opt_pi"]["state"] and not first["opt_v"]["state"]


def test_stages_recorded_before_the_option_read_as_not_carried(tmp_path: Path) -> None:
    out = tmp_path / "run"
    ck = _first_stage(out)
    for s in ck["config"]["stages"]:
        del s["carry"]
    torch.save(ck, out / CHECKPOINT)
    t = Trainer(_tiny(0.5, 1600), out)
    t.load(out / CHECKPOINT)
    assert [(s.name, s.carry) for s in t.stages] == [("stage2", False), ("stage2_lam0.5", False)]


def test_a_carried_stage_resumes_with_its_flag_and_without(tmp_path: Path) -> None:
    out = tmp_path / "run"
    _first_stage(out)
    args = ["ppo-nc", "--envs", "2", "--t-max", "400", "--out", str(out), "--resume", "--quiet",
            "--gae-lambda", "0.5", "--carry-optimizer"]
    assert train_main([*args, "--budget", "1200"]) == 0
    assert train_main([*args, "--budget", "1600"]) == 0  # the same command again: its stage goes on
    assert train_main([*args[:-1], "--budget", "2000"]) == 0  # the record decides, not the flag
    stages = read_checkpoint(out / CHECKPOINT)["config"]["stages"]
    assert [(s["name"], s["carry"]) for s in stages] == [("stage2", False), ("stage2_lam0.5", True)]


def test_the_flag_without_a_new_stage_is_refused_by_name(tmp_path: Path,
                                                         capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    base = ["ppo-nc", "--envs", "2", "--t-max", "400", "--out", str(out), "--quiet"]
    assert train_main([*base, "--budget", "400", "--carry-optimizer"]) == 2
    assert "--carry-optimizer: only with --resume" in capsys.readouterr().err
    assert not (out / CHECKPOINT).exists()
    assert train_main([*base, "--budget", "400"]) == 0
    before = (out / CHECKPOINT).read_bytes()
    assert train_main([*base, "--budget", "800", "--resume", "--carry-optimizer"]) == 2
    err = capsys.readouterr().err
    assert "--carry-optimizer, but this resume starts no new stage" in err and "stage2" in err
    assert (out / CHECKPOINT).read_bytes() == before  # nothing already produced is lost
