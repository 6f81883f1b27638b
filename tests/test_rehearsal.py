"""Stage-1 rehearsal in CRL's stage 2 (`python -m cacda_bench.train cacda-crl --stage2-rehearsal N`):
N of the run's environments fly stage 1's (scaled) crossing with LiDAR while the others fly stage 2's
obstacle field; both feed every update in proportion to their environments, the run resumes exactly,
a change of the rehearsal (its environments, scale or UAVs, `--rehearsal-uavs`) on resume is a new
stage, and bad values are refused by name."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
import torch

from cacda_bench.errors import UserInputError
from cacda_bench.policies.files import read_checkpoint
from cacda_bench.train.__main__ import main as train_main
from cacda_bench.train.ppo import PPOConfig
from cacda_bench.train.settings import StageSettings
from cacda_bench.train.sim2d import ABSENT
from cacda_bench.train.trainer import CHECKPOINT, METRICS, TrainConfig, Trainer
from tests.tiny import configured


def _cfg(**kw: object) -> TrainConfig:
    # stage 1: 1200 samples (3 iterations), then stage 2 with 1 of 3 environments rehearsing
    base: dict[str, object] = dict(method="cacda-crl", budget=2400, n_envs=3, checkpoint_every_iter=1,
                                   eval_every=0, max_steps=40, stage1_scale=(0.4, 0.8),
                                   stage=StageSettings(rehearsal=1, t_max=400),
                                   ppo=PPOConfig(epochs_pi=1, epochs_v=1))
    return configured(TrainConfig(**base), **kw)  # type: ignore[arg-type]


def test_stage_2_splits_its_environments_and_samples_between_the_two_scenes(tmp_path: Path) -> None:
    t = Trainer(_cfg(), tmp_path / "a")
    assert [len(t.collectors)] == [1] and t.sim.E == 3  # stage 1: all envs in its own crossing
    t.run(max_iterations=4)
    assert t.stage_idx == 1
    own, reh = (c.sim for c in t.collectors)
    assert (own.E, reh.E) == (2, 1)
    assert own.scene.obstacles and not reh.scene.obstacles and reh.config.lidar
    assert reh.config.scale == (0.4, 0.8) and own.config.scale == (1.0, 1.0)
    k = np.linalg.norm(reh.env_goals, axis=2) / np.linalg.norm(reh.goals, axis=1)
    assert np.all((k >= 0.4) & (k <= 0.8))
    # one rollout: each scene contributes at least its share of T_max (400 x E / 3), and the batch is both
    parts = [c.collect(t.model, -(-400 * c.sim.E // 3), 0.99, 0.95) for c in t.collectors]
    assert parts[0]["n"] >= 267 and parts[1]["n"] >= 134
    batch, _ = t.rollout()
    assert len(batch) >= 400
    stages = json.loads((tmp_path / "a" / "config.json").read_text())["stages"]
    assert [(s["rehearsal"], s["rehearsal_scale"]) for s in stages] == [(0, [1.0, 1.0]), (1, [0.4, 0.8])]
    t._save_policy("policy.pt")
    assert read_checkpoint(tmp_path / "a" / "policy.pt")["rehearsal"] == 1


def test_a_rehearsing_stage_2_resumes_exactly(tmp_path: Path) -> None:
    a = Trainer(_cfg(), tmp_path / "a")
    a.run(max_iterations=6)
    b = Trainer(_cfg(), tmp_path / "b")
    b.run(max_iterations=4)  # the checkpoint is inside stage 2
    b2 = Trainer(_cfg(), tmp_path / "b")
    b2.load(tmp_path / "b" / CHECKPOINT)
    assert b2.stage_idx == 1 and len(b2.collectors) == 2
    b2.run(max_iterations=2)
    assert (a.iteration, a.samples) == (b2.iteration, b2.samples)
    sa, sb = a.model.state_dict(), b2.model.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    for ca, cb in zip(a.collectors, b2.collectors, strict=True):
        np.testing.assert_array_equal(ca.sim.pos, cb.sim.pos)
        np.testing.assert_array_equal(ca.sim.env_goals, cb.sim.env_goals)
    ra = (tmp_path / "a" / METRICS).read_text().splitlines()
    rb = (tmp_path / "b" / METRICS).read_text().splitlines()

    def strip(rows: list[str]) -> list[dict[str, float]]:
        return [{k: v for k, v in json.loads(r).items() if not k.endswith("_s")} for r in rows]

    assert strip(ra) == strip(rb)


def test_resuming_with_another_rehearsal_trains_the_rest_as_a_new_stage(tmp_path: Path) -> None:
    b = Trainer(_cfg(rehearsal=0), tmp_path / "b")
    b.run(max_iterations=4)  # stage 2 without rehearsal: all 3 environments in the field
    assert b.stage_idx == 1 and len(b.collectors) == 1
    more = _cfg(rehearsal=2, rehearsal_scale=(0.5, 0.6), budget=3200)
    c = Trainer(more, tmp_path / "b")
    c.load(tmp_path / "b" / CHECKPOINT)
    c.run(max_iterations=2)
    assert [s.name for s in c.stages] == ["stage1", "stage2", "stage2_rehearse2"]
    assert c.stages[1].budget == b.stage_samples and c.stage_idx == 2
    own, reh = (col.sim for col in c.collectors)
    assert (own.E, reh.E) == (1, 2) and reh.config.scale == (0.5, 0.6)
    k = np.linalg.norm(reh.env_goals, axis=2) / np.linalg.norm(reh.goals, axis=1)
    assert np.all((k >= 0.5) & (k <= 0.6))
    stages = json.loads((tmp_path / "b" / "config.json").read_text())["stages"]
    assert [(s["rehearsal"], s["rehearsal_scale"]) for s in stages][-1] == (2, [0.5, 0.6])
    # a change inside stage 1 (not the run's last stage) is refused by its flag
    d = Trainer(_cfg(), tmp_path / "d")
    d.run(max_iterations=1)
    with pytest.raises(UserInputError,
                       match=r"--stage2-rehearsal 0 differs from the run's 1 \(scale 0.4-0.8\)"):
        Trainer(_cfg(rehearsal=0), tmp_path / "d").load(tmp_path / "d" / CHECKPOINT)


def test_the_cli_refuses_bad_rehearsals_by_name(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert train_main(["cacda-drl", "--stage2-rehearsal", "2", "--out", str(tmp_path / "x")]) == 2
    assert "cacda-drl has no stage 1 to rehearse" in capsys.readouterr().err
    assert train_main(["cacda-crl", "--stage2-rehearsal", "8", "--out", str(tmp_path / "y")]) == 2
    assert "--stage2-rehearsal 8: expected 0 <= N < --envs (8)" in capsys.readouterr().err
    assert train_main(["cacda-crl", "--stage2-rehearsal", "-1", "--out", str(tmp_path / "z")]) == 2
    capsys.readouterr()
    assert train_main(["cacda-crl", "--rehearsal-scale", "0.5", "1", "--out", str(tmp_path / "u")]) == 2
    assert "--rehearsal-scale: only with --stage2-rehearsal N > 0" in capsys.readouterr().err
    assert train_main(["cacda-crl", "--stage2-rehearsal", "2", "--rehearsal-scale", "0.8", "0.5",
                       "--out", str(tmp_path / "v")]) == 2
    assert "--rehearsal-scale 0.8 0.5: expected 0 < LO <= HI" in capsys.readouterr().err
    assert train_main(["cacda-crl", "--rehearsal-uavs", "4", "6", "--out", str(tmp_path / "w")]) == 2
    assert "--rehearsal-uavs: only with --stage2-rehearsal N > 0" in capsys.readouterr().err
    assert train_main(["cacda-crl", "--stage2-rehearsal", "2", "--rehearsal-uavs", "6", "13",
                       "--out", str(tmp_path / "t")]) == 2
    assert "--rehearsal-uavs 6 13: expected whole numbers 2 <= LO <= HI <= 12" in capsys.readouterr().err
    assert not any((tmp_path / d).exists() for d in "xyzuvwt")


def test_model_selection_scores_the_rehearsed_crossing_as_much_as_the_stages_scene(tmp_path: Path) -> None:
    t = Trainer(dataclasses.replace(_cfg(), eval_every=1), tmp_path / "a")
    t.run(max_iterations=4)
    rows = [json.loads(r) for r in (tmp_path / "a" / METRICS).read_text().splitlines()]
    s1, s2 = rows[0], rows[-1]
    assert s2["stage"] == "stage2" and "eval_rehearsal_score" not in s1
    assert s2["eval_score"] == pytest.approx((s2["eval_own_score"] + s2["eval_rehearsal_score"]) / 2)
    assert 0.0 <= s2["eval_rehearsal_success"] <= 1.0 and 0.0 <= s2["eval_rehearsal_collision"] <= 1.0


def test_resuming_with_sparse_rehearsal_trains_the_rest_as_a_new_stage(tmp_path: Path) -> None:
    b = Trainer(_cfg(), tmp_path / "b")
    b.run(max_iterations=4)  # in stage 2, rehearsing with all 12
    assert b.stage_idx == 1 and b.collectors[1].sim.config.uavs is None
    c = Trainer(_cfg(rehearsal_uavs=(4, 6), budget=3200), tmp_path / "b")
    c.load(tmp_path / "b" / CHECKPOINT)
    c.run(max_iterations=2)
    assert [s.name for s in c.stages] == ["stage1", "stage2", "stage2_rehearse1u4-6"]
    reh = c.collectors[1].sim
    assert reh.config.uavs == (4, 6) and 4 <= int(np.sum(reh.status[0] != ABSENT)) <= 6
    stages = json.loads((tmp_path / "b" / "config.json").read_text())["stages"]
    assert [s["rehearsal_uavs"] for s in stages] == [None, None, [4, 6]]
    c._save_policy("policy.pt")
    assert read_checkpoint(tmp_path / "b" / "policy.pt")["rehearsal_uavs"] == [4, 6]
    # resumed again with the same subset: the same stage goes on
    d = Trainer(_cfg(rehearsal_uavs=(4, 6), budget=3600), tmp_path / "b")
    d.load(tmp_path / "b" / CHECKPOINT)
    assert [s.name for s in d.stages] == ["stage1", "stage2", "stage2_rehearse1u4-6"]
