"""experiments/retrain/run.sh trains what its protocol (experiments/retrain/README.md) declares: the
current learner version's rules, Table 2's values, one budget for the three methods, fp32 on one thread;
and when a run reaches its budget it selects by the declared rule. A change of the trainer's defaults or
flags that would make the runs resume or restart under other rules fails here, before a run does."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from cacda_bench.train.__main__ import parser, train_config
from cacda_bench.train.ppo import Learner, PPOConfig
from cacda_bench.train.trainer.curriculum import plan

RUN_SH = Path(__file__).resolve().parents[1] / "experiments" / "retrain" / "run.sh"
README = RUN_SH.with_name("README.md")


def _args(method: str) -> list[str]:
    text = RUN_SH.read_text()
    common = re.search(r'COMMON="(.*?)"', text, re.S)
    budget = re.search(r"^BUDGET=(\d+)$", text, re.M)
    assert common is not None and budget is not None, f"{RUN_SH}: COMMON or BUDGET not found"
    args = ["--budget", budget.group(1), *shlex.split(common.group(1).replace("\\\n", " "))]
    if method == "cacda-crl":
        extra = re.search(r'extra="(--stage1-scale[^"]*)"', text)
        assert extra is not None, f"{RUN_SH}: CRL's options not found"
        args += shlex.split(extra.group(1))
    return args


@pytest.mark.parametrize("method", ["cacda-crl", "cacda-drl", "ppo-nc"])
def test_the_retraining_runs_train_under_the_declared_protocol(method: str, tmp_path: Path) -> None:
    cfg = train_config(parser().parse_args([method, "--out", str(tmp_path), *_args(method)]))
    assert cfg.learner == Learner()  # this learner version's rules, every one
    assert cfg.budget == 10_000_000 and cfg.threads == 1 and not cfg.ppo.bf16
    table2 = PPOConfig()
    assert (cfg.ppo.gamma, cfg.ppo.epochs_pi, cfg.ppo.epochs_v, cfg.ppo.beta0, cfg.ppo.kl_target, cfg.ppo.xi,
            cfg.ppo.lr_pi, cfg.ppo.beta_high, cfg.ppo.beta_low, cfg.ppo.alpha) == \
        (0.99, 20, 10, 1.0, 1.5e-3, 50.0, 5e-5, 2.0, 0.5, 1.5) == \
        (table2.gamma, table2.epochs_pi, table2.epochs_v, table2.beta0, table2.kl_target, table2.xi,
         table2.lr_pi, table2.beta_high, table2.beta_low, table2.alpha)
    stages = plan(cfg.method, cfg.budget, cfg.stage, cfg.stage1_scale)
    # CRL's curriculum splits the budget in half (stage 1, the partial network, then stage 2)
    assert [(s.name, s.budget) for s in stages] == ([("stage1", 5_000_000), ("stage2", 5_000_000)]
                                                    if method == "cacda-crl" else [("stage2", 10_000_000)])
    last = cfg.stage
    assert (last.t_max, last.lam, last.lr_v, last.sigma) == (8000, 0.95, 1e-3, 0.3)


def test_a_finished_run_is_selected_by_the_declared_rule() -> None:
    text = RUN_SH.read_text()
    select = re.search(r'^SELECT="(.*)"$', text, re.M)
    assert select is not None, f"{RUN_SH}: SELECT not found"
    rule = " ".join(README.read_text().split())  # the README's lines joined
    assert f"python -m cacda_bench.train.select runs/retrain/METHOD {select.group(1)}`" in rule
    assert "python -m cacda_bench.train.select $out $SELECT" in text
