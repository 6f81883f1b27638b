"""The stage settings, declared once (train/settings.py), checked as one table: every setting is a flag of
the trainer that reads back as given; two forms of a value compare equal; a resume with any one setting
changed ends the stage where it is and trains the rest of the budget as a new stage named by the change,
whose record, simulator and policy file carry the value, and a resume that cannot change it any more is
refused naming the flag. What each setting does is tested beside it (test_sigma.py, test_goal_floor.py,
...); CRL's rehearsal, which needs stage 1, in test_rehearsal.py."""

from __future__ import annotations

import dataclasses
import json
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import torch

from cacda_bench.policies.files import read_checkpoint
from cacda_bench.train.__main__ import main as train_main
from cacda_bench.train.__main__ import parser, train_config
from cacda_bench.train.rollout import Collector
from cacda_bench.train.settings import REHEARSAL_FIELDS, StageSettings, changes, resolve
from cacda_bench.train.trainer import CHECKPOINT, METRICS, Trainer
from cacda_bench.train.trainer import loop as trainer_loop
from tests.tiny import configured, tiny_config

# field: (a value other than the default, its part of the new stage's name, settings the run needs first)
CHANGED: dict[str, tuple[Any, str, dict[str, Any]]] = {
    "motion": ("world_lag", "world_lag", {}),
    "visibility": ("ring", "ring", {}),
    "rotate": (True, "rotate", {}),
    "shift": (5.0, "shift5", {}),
    "random_obstacles": (True, "randobst", {}),
    "moving_obstacles": (2, "moving2", {}),
    "goal_obstacles": (2, "goal2", {"random_obstacles": True}),
    "goal_starts": (0.25, "gstart0.25", {}),
    "scatter_obstacles": (True, "scatter", {"random_obstacles": True}),
    "sigma": (0.15, "sigma0.15", {}),
    "clearance": (2.0, "clear2", {}),
    "proximity": ((0.1, 1.5), "prox0.1-1.5", {}),
    "t_max": (800, "tmax800", {}),
    "lam": (0.5, "lam0.5", {}),
    "lr_v": (1e-4, "lrv0.0001", {}),
    "comm_range": (5.0, "comm5", {}),
    "goal_floor": (3.0, "gfloor3", {}),
}
FIELDS = list(dataclasses.fields(StageSettings))


@dataclasses.dataclass
class Used:
    """What the new stage's rollouts and updates were given, spied on while it trains."""
    t_max: set[int] = dataclasses.field(default_factory=set)
    lam: set[float] = dataclasses.field(default_factory=set)
    lr_v: set[float] = dataclasses.field(default_factory=set)


def _one(values: set[Any]) -> Any:
    """The one value given every time, or all of them when they differ."""
    return next(iter(values)) if len(values) == 1 else values


# where a setting acts, read back once the new stage has trained (the simulator's config, the policy file
# and the stage record are checked for every setting)
IN_USE: dict[str, Callable[[Trainer, Used], Any]] = {
    "sigma": lambda t, used: t.model.sigma,
    "clearance": lambda t, used: float(t.sim.rew_cfg[8]),
    "proximity": lambda t, used: tuple(float(x) for x in t.sim.rew_cfg[-2:]),
    "t_max": lambda t, used: _one(used.t_max),
    "lam": lambda t, used: _one(used.lam),
    "lr_v": lambda t, used: _one(used.lr_v),
}


def test_the_table_covers_every_setting_but_the_rehearsal() -> None:
    assert set(CHANGED) | set(REHEARSAL_FIELDS) == {f.name for f in FIELDS}


@pytest.mark.parametrize("field", FIELDS, ids=lambda f: f.name)
def test_every_setting_is_a_flag_that_reads_back_as_given(field: dataclasses.Field) -> None:
    flag = field.metadata["setting"].flag
    rehearsal = {"rehearsal": 2, "rehearsal_scale": (0.5, 1.0), "rehearsal_uavs": (4, 12)}
    value = CHANGED[field.name][0] if field.name in CHANGED else rehearsal[field.name]
    given = [] if value is True else [str(v) for v in (value if isinstance(value, tuple) else (value,))]
    args = parser().parse_args(["cacda-drl", f"--{flag}", *given])
    assert train_config(args).stage == StageSettings(**{field.name: value})
    assert train_config(parser().parse_args(["cacda-drl"])).stage == StageSettings()  # the paper's defaults


def test_two_forms_of_a_value_compare_equal() -> None:
    a = StageSettings(shift=5, proximity=[0.1, 1.5], t_max=800.0,  # type: ignore[arg-type]
                      rehearsal_uavs=[4, 12])  # type: ignore[arg-type]
    b = StageSettings(shift=5.0, proximity=(0.1, 1.5), t_max=800, rehearsal_uavs=(4, 12))
    assert a == b and not changes(resolve(a, (1.0, 1.0)), resolve(b, (1.0, 1.0)))
    assert StageSettings(proximity=(0.0, 2.0)) == StageSettings()  # off is off whatever its range


@pytest.mark.parametrize("field", sorted(CHANGED))
def test_a_change_is_named_by_its_flag_and_part(field: str) -> None:
    value, part, base = CHANGED[field]
    old = resolve(StageSettings(**base), (1.0, 1.0))
    new = dataclasses.replace(old, **{field: value})
    (flag, got, was, name), = changes(new, old)
    setting = next(f for f in FIELDS if f.name == field).metadata["setting"]
    assert (flag, got, was, name) == (setting.flag, getattr(new, field), getattr(old, field), part)


@pytest.fixture(scope="module")
def base_runs(tmp_path_factory: pytest.TempPathFactory) -> Callable[[dict[str, Any]], Path]:
    """The finished tiny run of each base setting the table needs, trained once: each test resumes its
    own copy."""
    runs: dict[str, Path] = {}

    def run(base: dict[str, Any]) -> Path:
        key = ",".join(f"{k}={v}" for k, v in sorted(base.items()))
        if key not in runs:
            runs[key] = tmp_path_factory.mktemp("base") / "run"
            Trainer(configured(tiny_config(method="cacda-drl", eval_every=1), **base), runs[key]).run()
        return runs[key]
    return run


@pytest.mark.slow
@pytest.mark.parametrize("field", sorted(CHANGED))
def test_a_resume_with_a_setting_changed_trains_the_rest_as_a_new_stage(
        field: str, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
        base_runs: Callable[[dict[str, Any]], Path]) -> None:
    value, part, base = CHANGED[field]
    cfg = configured(tiny_config(method="cacda-drl", eval_every=1), **base)
    out = tmp_path / "run"
    shutil.copytree(base_runs(base), out)
    done = int(read_checkpoint(out / CHECKPOINT)["samples"])
    default = getattr(cfg.stage, field)
    t = Trainer(configured(cfg, budget=1600, **{field: value}), out)
    t.load(out / CHECKPOINT)
    new = getattr(dataclasses.replace(t.cfg.stage, **{field: value}), field)  # as normalised
    assert [(s.name, getattr(s, field), s.budget) for s in t.stages] == [
        ("stage2", default, done), (f"stage2_{part}", new, 1600 - done)]
    used = Used()
    collect, update = Collector.collect, trainer_loop.update

    def spy_collect(self: Collector, model: Any, t_max: int, gamma: float, lam: float) -> Any:
        used.t_max.add(t_max)
        used.lam.add(lam)
        return collect(self, model, t_max, gamma, lam)

    def spy_update(model: Any, opt_pi: Any, opt_v: torch.optim.Optimizer, *args: Any, **kw: Any) -> Any:
        used.lr_v.update(g["lr"] for g in opt_v.param_groups)
        return update(model, opt_pi, opt_v, *args, **kw)

    monkeypatch.setattr(Collector, "collect", spy_collect)
    monkeypatch.setattr(trainer_loop, "update", spy_update)
    t.run()
    monkeypatch.undo()
    rows = [json.loads(r) for r in (out / METRICS).read_text().splitlines()]
    assert {r["stage"] for r in rows if r["samples_total"] > done} == {f"stage2_{part}"}
    if field in IN_USE:
        assert IN_USE[field](t, used) == new
    # a resume that goes on with the new value extends that stage
    more = Trainer(configured(cfg, budget=2000, **{field: value}), out)
    more.load(out / CHECKPOINT)
    assert [s.name for s in more.stages] == ["stage2", f"stage2_{part}"]
    recorded = [s[field] for s in json.loads((out / "config.json").read_text())["stages"]]
    assert [tuple(v) if isinstance(v, list) else v for v in recorded] == [default, new]
    if hasattr(t.sim.config, field):
        assert getattr(t.sim.config, field) == new
    ck = read_checkpoint(out / "policy.pt")
    assert ck["stage"] == f"stage2_{part}"
    if field in ck:  # the policy file records what the bench must repeat (ranges, floors, layouts, ...)
        assert (tuple(ck[field]) if isinstance(ck[field], list) else ck[field]) == new
    # the CLI names the flag when the run cannot change it any more (its budget spent)
    done = int(read_checkpoint(out / CHECKPOINT)["samples"])
    base_flags = [f"--{f.metadata['setting'].flag}" for f in FIELDS if f.name in base]
    assert train_main(["cacda-drl", "--budget", str(done), "--envs", "2", "--out", str(out), "--resume",
                       "--t-max", "400", "--quiet", *base_flags]) == 2
    flag = next(f for f in FIELDS if f.name == field).metadata["setting"].flag
    shown = 400 if field == "t_max" else default
    assert f"--{flag} {shown} differs from the run's {new}" in capsys.readouterr().err
