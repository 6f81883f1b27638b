"""The critic's Adam step as a stage setting (`python -m cacda_bench.train METHOD --critic-lr LR`, Table 2's
lr_φ 1e-3): a resume with another LR trains the rest as a new stage whose critic fits take that step (the
table of test_stage_settings.py), with, under --carry-optimizer, the stage before's moments (here); a step
that is not positive is refused by name."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest
import torch

from cacda_bench.errors import UserInputError
from cacda_bench.policies.files import read_checkpoint
from cacda_bench.train.__main__ import main as train_main
from cacda_bench.train.trainer import CHECKPOINT, Trainer
from cacda_bench.train.trainer import loop as trainer_loop
from tests.tiny import tiny_config


def _tiny(lr_v: float, budget: int = 800, carry: bool = False) -> Any:
    return tiny_config(budget=budget, carry_optimizer=carry, lr_v=lr_v)


def _spy_updates(monkeypatch: pytest.MonkeyPatch) -> list[dict[str, Any]]:
    """Each update's critic step size and Adam state, as given to it."""
    seen: list[dict[str, Any]] = []
    real = trainer_loop.update

    def spy(model: Any, opt_pi: Any, opt_v: torch.optim.Optimizer, *args: Any, **kw: Any) -> Any:
        seen.append({"lr": [g["lr"] for g in opt_v.param_groups],
                     "state": copy.deepcopy(opt_v.state_dict()["state"])})
        return real(model, opt_pi, opt_v, *args, **kw)

    monkeypatch.setattr(trainer_loop, "update", spy)
    return seen


def test_a_carried_stage_takes_its_own_step_over_the_moments_before(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "run"
    Trainer(_tiny(1e-3), out).run()
    ck = read_checkpoint(out / CHECKPOINT)
    seen = _spy_updates(monkeypatch)
    t = Trainer(_tiny(1e-4, budget=1600, carry=True), out)
    t.load(out / CHECKPOINT)
    t.run(max_iterations=1)
    assert seen[0]["lr"] == [1e-4]
    assert seen[0]["state"].keys() == ck["opt_v"]["state"].keys()
    assert all(torch.equal(seen[0]["state"][k]["exp_avg"], ck["opt_v"]["state"][k]["exp_avg"])
               for k in seen[0]["state"])


@pytest.mark.parametrize("lr", [0.0, -1e-3, float("nan"), float("inf")])
def test_a_bad_critic_step_is_refused_by_name(lr: float, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(UserInputError, match=r"--critic-lr .*: expected an Adam step size > 0"):
        Trainer(_tiny(lr), Path("/nonexistent/x"))
    assert train_main(["ppo-nc", "--critic-lr", str(lr), "--out", "/nonexistent/x"]) == 2
    assert f"--critic-lr {lr}: expected an Adam step size > 0" in capsys.readouterr().err
