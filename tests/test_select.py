"""Post-hoc model selection: snapshots kept by the trainer, flown on the training scenes only."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import pytest
import torch

from cacda_bench.policies.files import SELECTED, read_checkpoint, write_compressed
from cacda_bench.train.ppo import PPOConfig
from cacda_bench.train.select import beats, candidates, main, mean_se, select
from cacda_bench.train.settings import StageSettings
from cacda_bench.train.trainer import SNAPSHOTS, TrainConfig, Trainer
from tests.tiny import configured


def _cfg(budget: int = 4000) -> TrainConfig:
    return TrainConfig(method="cacda-crl", budget=budget, n_envs=2, checkpoint_every_iter=1, eval_every=2,
                       max_steps=60, snapshots=True, stage=StageSettings(t_max=400),
                       ppo=PPOConfig(epochs_pi=2, epochs_v=2))


@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sel") / "run"
    Trainer(_cfg(), out).run()
    return out


def test_the_trainer_keeps_each_evaluated_stage2_actor(run: Path) -> None:
    rows = [json.loads(r) for r in (run / "metrics.jsonl").read_text().splitlines()]
    evaluated = [r["iteration"] for r in rows if "eval_score" in r and r["stage"] == "stage2"]
    snaps = sorted(p.name for p in (run / SNAPSHOTS).glob("*.pt"))
    assert evaluated and snaps == [f"iter{i:05d}.pt" for i in evaluated]  # stage 1's are not kept
    last = read_checkpoint(run / SNAPSHOTS / snaps[-1])
    assert last["selected"]["iteration"] == evaluated[-1] and last["stage"] == "stage2"


def test_selection_picks_the_best_candidate_on_the_training_scenes(run: Path) -> None:
    r = select(run, ("stage1", "stage2"), sampled=1, top=2, max_steps=60, log=lambda s: None)
    files = [c["file"] for c in r["candidates"]]
    assert files[-1] == "policy.pt" and len(files) == 3  # the 2 best in-loop snapshots + policy.pt
    for c in r["candidates"]:
        assert c["score"] == pytest.approx(c["stage1"]["score"] + c["stage2"]["score"])
    best = max(c["score"] for c in r["candidates"])
    chosen = next(c for c in r["candidates"] if c["file"] == r["selected"])
    assert chosen["score"] == pytest.approx(best, abs=1e-9)
    sel, src = read_checkpoint(run / SELECTED), read_checkpoint(run / r["selected"])
    assert all(torch.equal(sel["actor"][k], src["actor"][k]) for k in src["actor"])
    pol = read_checkpoint(run / "policy.pt")
    assert sel["samples"] == pol["samples"] and sel["finished"] == pol["finished"]  # the run's state
    assert sel["selected"]["iteration"] == chosen["iteration"] and sel["selected"]["by"] == "train.select"
    assert json.loads((run / "selection.json").read_text())["selected"] == r["selected"]


def test_equal_scores_go_to_the_later_iteration_whatever_the_rounding_of_their_sums() -> None:
    # two real PPO-NC candidates (a 2026 selection): crossing -49/72 and field +1/96 (iteration 580), crossing
    # -13/18 and field +5/96 (iteration 670), both -193/288, which the float sums miss by one bit
    early = {"iteration": 580, "score": -0.6805555555555555 + 0.01041666666666663}
    late = {"iteration": 670, "score": -0.7222222222222223 + 0.05208333333333337}
    assert early["score"] != late["score"]
    assert beats(late, early) and not beats(early, late)
    better = {"iteration": 10, "score": early["score"] + 1 / 48}  # one more UAV of 48 arriving
    assert beats(better, late) and not beats(late, better)


def test_mean_se_is_the_mean_and_the_spread_over_root_n() -> None:
    # two values a, b: sample std |a - b| / sqrt(2), so SE |a - b| / 2; a constant has none
    assert mean_se([1.0, 3.0]) == pytest.approx((2.0, 1.0))
    assert mean_se([0.5] * 4) == (0.5, 0.0)
    m, se = mean_se([0.0, 1.0, 2.0, 3.0])  # var 5/3 by n - 1
    assert (m, se) == pytest.approx((1.5, (5 / 3) ** 0.5 / 2))
    with pytest.raises(ValueError, match="at least 2"):
        mean_se([1.0])


def test_the_last_selections_choice_stays_a_candidate_when_the_in_loop_ranking_drops_it(
        tmp_path: Path) -> None:
    run = tmp_path / "run"
    (run / "snapshots").mkdir(parents=True)
    for i in (5, 10, 15, 20):
        (run / "snapshots" / f"iter{i:05d}.pt").write_bytes(b"")
    rows = [{"iteration": i, "stage": "stage2", "eval_score": s} for i, s in ((5, 0.1), (10, 0.4),
                                                                              (15, 0.3), (20, 0.2))]
    (run / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    names = lambda: [p.name for p in candidates(run, top=1)]  # noqa: E731
    assert names() == ["iter00010.pt"]  # the in-loop best only
    for it, kept in ((5, ["iter00005.pt", "iter00010.pt"]), (10, ["iter00010.pt"]), (99, ["iter00010.pt"])):
        # the choice by iteration (its file may be policy.pt then), oldest first, once each; 99: gone
        (run / "selection.json").write_text(json.dumps({"selected": "policy.pt", "selected_iteration": it}))
        assert names() == kept


def test_scaled_crossings_score_their_mean_each_flown_at_its_size(run: Path, tmp_path: Path,
                                                                  capsys: pytest.CaptureFixture) -> None:
    from cacda_bench.policies.learned import load_policy
    from cacda_bench.train.trainer import evaluate_policy

    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    r = select(copy, ("stage1",), sampled=0, top=1, max_steps=60, log=lambda s: None,
               crossing_scales=(0.4, 1.0))
    assert r["crossing_scales"] == [0.4, 1.0]
    c = r["candidates"][-1]
    by = c["stage1"]["by_scale"]
    assert set(by) == {"0.4", "1"}
    assert c["score"] == pytest.approx((by["0.4"]["score"] + by["1"]["score"]) / 2)
    _, model = load_policy(copy / c["file"])
    small = evaluate_policy(model, "stage1", lidar=True, comm=True, max_steps=60, scale=(0.4, 0.4))
    assert by["0.4"]["mean_action"] == small  # the crossing flown at 0.4 of Table 3's size
    assert read_checkpoint(copy / SELECTED)["selected"]["crossing_scales"] == [0.4, 1.0]
    for bad in ("0", "1.5"):
        assert main([str(copy), "--crossing-scales", bad]) == 2
        assert f"--crossing-scales {float(bad)}: expected factors in (0, 1]" in capsys.readouterr().err


def test_sparse_crossings_fly_their_own_subsets_of_the_uavs(run: Path, tmp_path: Path,
                                                            capsys: pytest.CaptureFixture,
                                                            monkeypatch: pytest.MonkeyPatch) -> None:
    import cacda_bench.train.select as sel
    from cacda_bench.train.trainer import ROTATED_EVALS, evaluate_policy

    flown: list[dict] = []

    def spy(model: object, scene: str, **kw: object) -> dict[str, float]:
        flown.append({"scene": scene} | kw)
        return evaluate_policy(model, scene, **kw)  # type: ignore[arg-type]

    monkeypatch.setattr(sel, "evaluate_policy", spy)
    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    r = select(copy, ("stage1", "stage2"), sampled=1, top=1, max_steps=60, log=lambda s: None,
               crossing_scales=(0.5, 1.0), crossing_uavs=(4, 6))
    crossing = [f for f in flown if f["scene"] == "stage1"]
    field = [f for f in flown if f["scene"] == "stage2"]
    # every crossing episode sparse, ROTATED_EVALS mean-action draws at each size; the field as before
    assert crossing and all(f["uavs"] == (4, 6) for f in crossing)
    assert {(f["scale"], f["n_envs"]) for f in crossing if f["deterministic"]} == {
        ((0.5, 0.5), ROTATED_EVALS), ((1.0, 1.0), ROTATED_EVALS)}
    assert field and all(f["uavs"] is None for f in field)
    assert r["crossing_uavs"] == [4, 6]
    assert read_checkpoint(copy / SELECTED)["selected"]["crossing_uavs"] == [4, 6]
    assert main([str(copy), "--crossing-uavs", "1", "6"]) == 2
    assert "--crossing-uavs 1 6: expected whole numbers 2 <= LO <= HI <= 12" in capsys.readouterr().err


def test_selection_refuses_evaluation_scenes_and_missing_runs(run: Path, tmp_path: Path,
                                                              capsys: pytest.CaptureFixture) -> None:
    assert main([str(run), "--scenes", "scene1"]) == 2
    assert "training scenes only" in capsys.readouterr().err
    assert main([str(tmp_path / "nope")]) == 2
    assert "no such run folder" in capsys.readouterr().err
    (tmp_path / "empty").mkdir()
    assert main([str(tmp_path / "empty")]) == 2
    assert "no snapshots and no policy.pt" in capsys.readouterr().err
    selected = run / SELECTED
    before = selected.read_bytes() if selected.exists() else None
    for flag in ("--max-steps", "--threads"):
        assert main([str(run), flag, "0"]) == 2
        assert f"{flag} 0: expected an integer >= 1" in capsys.readouterr().err
    assert (selected.read_bytes() if selected.exists() else None) == before  # nothing written


def test_selection_refuses_a_mismatched_snapshot_by_name(run: Path, tmp_path: Path,
                                                         capsys: pytest.CaptureFixture) -> None:
    bad_run = tmp_path / "bad"
    shutil.copytree(run, bad_run)
    snap = sorted((bad_run / SNAPSHOTS).glob("*.pt"))[0]
    ck = read_checkpoint(snap)
    write_compressed(ck | {"network": ck["network"] | {"arch_version": 1}}, snap)
    (bad_run / SELECTED).unlink(missing_ok=True)
    assert main([str(bad_run), "--top", "0", "--sampled", "0", "--max-steps", "10"]) == 2
    err = capsys.readouterr().err
    assert str(snap) in err and "not the full network of version" in err
    assert not (bad_run / SELECTED).exists()  # nothing selected from a refused candidate set


def test_the_eval_flies_the_selection_and_a_resumed_run_drops_it(run: Path, tmp_path: Path,
                                                                 monkeypatch) -> None:
    import cacda_bench.policies.learned as learned

    shutil.copytree(run, tmp_path / "cacda-crl")
    (tmp_path / "cacda-crl" / SELECTED).unlink(missing_ok=True)
    assert learned.run_policy(tmp_path / "cacda-crl") == tmp_path / "cacda-crl" / "policy.pt"
    select(tmp_path / "cacda-crl", ("stage1",), sampled=0, top=1, max_steps=30, log=lambda s: None)
    assert learned.run_policy(tmp_path / "cacda-crl") == tmp_path / "cacda-crl" / SELECTED
    t = Trainer(_cfg(budget=4400), tmp_path / "cacda-crl")  # the run goes on: its selection is stale
    t.load(tmp_path / "cacda-crl" / "checkpoint.pt")
    t.run(max_iterations=1)
    assert not (tmp_path / "cacda-crl" / SELECTED).exists()
    assert learned.run_policy(tmp_path / "cacda-crl") == tmp_path / "cacda-crl" / "policy.pt"


def test_every_candidate_flies_in_the_last_stages_models_and_each_stage_gets_its_top(
        tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    from cacda_bench.policies.learned import load_policy
    from cacda_bench.train.trainer import evaluate_policy

    out = tmp_path / "drl"
    cfg = TrainConfig(method="cacda-drl", budget=1600, n_envs=2, checkpoint_every_iter=1, eval_every=1,
                      max_steps=40, snapshots=True, stage=StageSettings(t_max=400),
                      ppo=PPOConfig(epochs_pi=2, epochs_v=2))
    Trainer(cfg, out).run()
    ring = configured(cfg, budget=3200, motion="world_lag", visibility="ring")
    t = Trainer(ring, out)
    t.load(out / "checkpoint.pt")
    t.run()
    rows = [json.loads(r) for r in (out / "metrics.jsonl").read_text().splitlines()]
    assert {r["stage"] for r in rows} == {"stage2", "stage2_world_lag_ring"}
    r = select(out, ("stage2",), sampled=0, top=1, max_steps=40, log=lambda s: None)
    assert (r["motion"], r["visibility"]) == ("world_lag", "ring")
    files = [c["file"] for c in r["candidates"]]
    assert files[-2:] == ["policy_stage2.pt", "policy.pt"]  # the earlier stage's in-loop choice too
    snaps = [c for c in r["candidates"] if c["file"].startswith("snapshots/")]
    stage_of = {x["iteration"]: x["stage"] for x in rows}
    assert sorted(stage_of[c["iteration"]] for c in snaps) == ["stage2", "stage2_world_lag_ring"]
    first = next(c for c in snaps if stage_of[c["iteration"]] == "stage2")
    _, model = load_policy(out / first["file"])
    with torch.no_grad():
        again = evaluate_policy(model, "stage2", lidar=True, comm=True, n_envs=1, max_steps=40,
                                deterministic=True, motion="world_lag", visibility="ring")
    assert first["stage2"]["mean_action"] == again  # the unicycle stage's actor, flown in the ring model
    assert read_checkpoint(out / SELECTED)["selected"]["visibility"] == "ring"
    # --like: every candidate flies in another file's stage's models instead (here the first stage's)
    like = out / "policy_stage2.pt"
    r = select(out, ("stage2",), sampled=0, top=1, max_steps=40, log=lambda s: None, like=like)
    assert (r["motion"], r["visibility"], r["like"]) == ("unicycle", "full", str(like))
    first = next(c for c in r["candidates"] if c["iteration"] == first["iteration"])
    with torch.no_grad():
        again = evaluate_policy(model, "stage2", lidar=True, comm=True, n_envs=1, max_steps=40,
                                deterministic=True)
    assert first["stage2"]["mean_action"] == again
    assert main([str(out), "--like", str(tmp_path / "nope.pt")]) == 2
    assert f"--like {tmp_path / 'nope.pt'}: no such policy file" in capsys.readouterr().err


def test_sampled_episodes_draw_every_candidate_with_the_same_sigma(run: Path, tmp_path: Path,
                                                                   monkeypatch: pytest.MonkeyPatch,
                                                                   capsys: pytest.CaptureFixture) -> None:
    """A candidate trained with less noise (train --sigma) is sampled with the selection's sigma, not
    the one its file records."""
    import cacda_bench.train.select as sel_mod

    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    ck = read_checkpoint(copy / "policy.pt")
    write_compressed(ck | {"network": ck["network"] | {"sigma": 0.05}}, copy / "policy.pt")
    flown: list[tuple[bool, float]] = []
    real = sel_mod.evaluate_policy

    def spy(model, *a, **kw):  # type: ignore[no-untyped-def]
        flown.append((bool(kw["deterministic"]), float(model.sigma)))
        return real(model, *a, **kw)

    monkeypatch.setattr(sel_mod, "evaluate_policy", spy)
    for sigma in (0.3, 0.2):
        flown.clear()
        r = select(copy, ("stage1",), sampled=1, top=1, max_steps=60, log=lambda s: None, sigma=sigma)
        sampled = [s for det, s in flown if not det]
        assert len(sampled) == len(r["candidates"]) and set(sampled) == {sigma}
        assert r["sigma"] == sigma and read_checkpoint(copy / SELECTED)["selected"]["sigma"] == sigma
    assert read_checkpoint(copy / "policy.pt")["network"]["sigma"] == 0.05  # the file is left as it was
    for bad in ("0", "2"):
        assert main([str(copy), "--sigma", bad]) == 2
        assert f"--sigma {float(bad)}: expected a standard deviation in (0, 1]" in capsys.readouterr().err


def _once_and_again(run: Path, tmp_path: Path, top: int, **kw: Any) -> tuple[Path, dict, dict]:
    """A copy of the run, its one-shot selection and its selection with `kw` (repeats, finalists)."""
    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    flown = [select(copy, ("stage1", "stage2"), sampled=1, top=top, max_steps=60, log=lambda s: None, **k)
             for k in ({}, kw)]
    return copy, flown[0], flown[1]


def test_repeats_score_the_mean_of_their_own_draws_the_first_being_the_one_shot_selection(
        run: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    copy, once, twice = _once_and_again(run, tmp_path, top=1, repeats=3)
    assert [c["file"] for c in twice["candidates"]] == [c["file"] for c in once["candidates"]]
    for a, b in zip(once["candidates"], twice["candidates"], strict=True):
        assert b["scores"][0] == pytest.approx(a["score"], abs=1e-12)  # repeat 0 is seed 0's flight
        assert b["score"] == pytest.approx(sum(b["scores"]) / 3)
        m = b["score"]
        assert b["score_se"] == pytest.approx((sum((x - m) ** 2 for x in b["scores"]) / 2 / 3) ** 0.5)
        for scene in ("stage1", "stage2"):
            assert len(b[scene]["repeats"]) == 3
            assert b[scene]["score"] == pytest.approx(sum(r["score"] for r in b[scene]["repeats"]) / 3)
        assert b["score"] == pytest.approx(b["stage1"]["score"] + b["stage2"]["score"])
        # the stage-1 crossing in its fixed layout: the mean action flies the same in every repeat
        firsts = [r["mean_action"] for r in b["stage1"]["repeats"]]
        assert all(f == firsts[0] for f in firsts)
    chosen = next(c for c in twice["candidates"] if c["file"] == twice["selected"])
    assert chosen["score"] == pytest.approx(max(c["score"] for c in twice["candidates"]), abs=1e-9)
    assert twice["repeats"] == 3 and read_checkpoint(copy / SELECTED)["selected"]["repeats"] == 3
    assert main([str(copy), "--repeats", "0"]) == 2
    assert "--repeats 0: expected at least 1" in capsys.readouterr().err


def test_finalists_are_the_one_shot_best_and_only_they_fly_the_other_repeats(
        run: Path, tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    copy, once, final = _once_and_again(run, tmp_path, top=2, repeats=2, finalists=1)
    ranked = max(once["candidates"], key=lambda c: (round(c["score"], 9), c["iteration"]))
    chosen = [c for c in final["candidates"] if c.get("finalist")]
    assert [c["file"] for c in chosen] == [ranked["file"]] == [final["selected"]]
    assert len(chosen[0]["scores"]) == 2
    assert chosen[0]["scores"][0] == pytest.approx(ranked["score"], abs=1e-12)
    for a, b in zip(once["candidates"], final["candidates"], strict=True):
        if not b.get("finalist"):
            assert b == a  # flown once, as the one-shot selection flew it
    for bad in (["--repeats", "1", "--finalists", "2"], ["--repeats", "2", "--finalists", "-1"]):
        assert main([str(copy), *bad]) == 2
        assert f"--finalists {bad[-1]}: expected 0" in capsys.readouterr().err


def test_finalists_are_distinct_actors_when_a_stage_file_repeats_a_snapshot(run: Path,
                                                                            tmp_path: Path) -> None:
    copy = tmp_path / "run"
    shutil.copytree(run, copy)
    once = select(copy, ("stage2",), sampled=1, top=2, max_steps=60, log=lambda s: None)
    best = max(once["candidates"], key=lambda c: (round(c["score"], 9), c["iteration"]))
    shutil.copyfile(copy / best["file"], copy / "policy_stage2_again.pt")  # the same actor, another file
    final = select(copy, ("stage2",), sampled=1, top=2, max_steps=60, log=lambda s: None, repeats=2,
                   finalists=2)
    files = [c["file"] for c in final["candidates"]]
    assert "policy_stage2_again.pt" in files and best["file"] in files
    chosen = [read_checkpoint(copy / c["file"])["actor"] for c in final["candidates"] if c.get("finalist")]
    distinct = []
    for c in final["candidates"]:
        a = read_checkpoint(copy / c["file"])["actor"]
        if not any(all(torch.equal(a[k], d[k]) for k in a) for d in distinct):
            distinct.append(a)
    assert len(distinct) >= 2 and len(chosen) == 2  # the copy ties the best: unchecked, both would be
    assert not all(torch.equal(chosen[0][k], chosen[1][k]) for k in chosen[0])
