"""Scene families (model/families.py) and eval over them: generated scenes are valid scene files,
reproducible bit for bit from (family, parameters, seed), what their parameters say; eval flies one
trial per seed, aggregates per method, names the worst seeds with a command that flies one again
(and it does: the same figures); bad families, parameters and seeds are refused by name, exit 2."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cacda_bench.errors import UserInputError
from cacda_bench.eval.__main__ import main
from cacda_bench.model.families import FAMILIES, generate, parse, parse_seeds, scene_yaml
from cacda_bench.model.scene import MIN_START_SEPARATION, load_scene


@pytest.mark.parametrize("spec", ["family:swap", "family:swap:n=12,jitter=0,movers=2",
                                  "family:pillars:pillars=8", "family:crossing:flows=3,per_flow=4",
                                  "family:polygons:count=10", "family:swap:n=24,radius=12"])
def test_generated_scenes_are_valid_reproducible_and_as_asked(spec: str, tmp_path: Path) -> None:
    name, p = parse(spec)
    texts = []
    for seed in range(6):
        s = generate(name, p, seed)
        assert scene_yaml(name, p, seed) == scene_yaml(name, p, seed)  # bit for bit
        texts.append(scene_yaml(name, p, seed))
        starts = np.array([u.start for u in s.uavs])
        d = np.hypot(*(starts[:, None] - starts[None]).transpose(2, 0, 1)) + np.eye(len(starts)) * 1e9
        assert d.min() >= MIN_START_SEPARATION
        n = int(p["flows"] * p["per_flow"]) if name == "crossing" else int(p["n"])
        assert s.n_uavs == n and len(s.dynamic_obstacles) == int(p["movers"])
        want = {"pillars": "pillars", "polygons": "count"}.get(name)
        assert len(s.obstacles) == (int(p[want]) if want else 0)
        f = tmp_path / f"{s.name}_v1.yaml"  # the written file reads back as the same scene
        f.write_text(texts[-1])
        assert load_scene(f).uavs == s.uavs and load_scene(f).obstacles == s.obstacles
    assert len(set(texts)) == len(texts)  # seeds differ


def test_bad_families_parameters_and_seeds_are_refused_by_name() -> None:
    for spec, msg in [("family:nope", "unknown family 'nope'"), ("family:swap:m=3", "key one of"),
                      ("family:swap:n=1", "n=1 must be a whole number in"),
                      ("family:swap:n=2.5", "whole number"), ("family:swap:radius=x", "is not a number"),
                      ("family:swap:radius=inf", "must be a number")]:
        with pytest.raises(UserInputError, match=msg):
            parse(spec)
    for text, msg in [("5-2", "empty or negative"), ("", "no seeds"), ("1,1", "more than once"),
                      ("a", "not N")]:
        with pytest.raises(UserInputError, match=msg):
            parse_seeds(text)
    assert parse_seeds("0-2,7") == [0, 1, 2, 7]
    name, p = parse("family:pillars:pillars=40,pillar_r=2")
    with pytest.raises(UserInputError, match="family pillars seed 3: cannot place pillar"):
        generate(name, p, 3)


def test_every_family_is_listed_with_its_parameters(capsys: pytest.CaptureFixture) -> None:
    assert main(["--families"]) == 0
    out = capsys.readouterr().out
    for name, (_, params) in FAMILIES.items():
        assert out.count(f"{name}:") >= 1 and all(f"    {k}=" in out for k in params)


@pytest.mark.parametrize("args, message", [
    (["family:swap"], "a family needs --seeds"),
    (["family:swap", "--seeds", "4-1"], "empty or negative range"),
    (["family:swap:k=1", "--seeds", "1"], "key one of"),
    (["scene2", "--seeds", "1-3"], "seeds are for a family"),
    (["scene2", "--write-scenes", "x"], "is not a family"),
])
def test_bad_family_runs_exit_2_naming_the_input(args: list[str], message: str, tmp_path: Path,
                                                 capsys: pytest.CaptureFixture) -> None:
    assert main([*args, "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert message in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_eval_over_a_family_flies_one_trial_per_seed_and_its_worst_seeds_replay(tmp_path: Path) -> None:
    spec = "family:pillars:pillars=6"
    assert main([spec, "--seeds", "0-3", "--methods", "nh-orca", "--out", str(tmp_path / "a"), "--quiet",
                 "--workers", "2"]) == 0
    res = json.loads((tmp_path / "a" / "results.json").read_text())
    rows = res["methods"]["nh-orca"]["trials"]
    assert [r["seed"] for r in rows] == [0, 1, 2, 3] and [r["scene"] for r in rows] == \
        [f"pillars-s{s}_v1" for s in range(4)]
    agg = res["aggregates"]["nh-orca"]
    assert agg["scenes"] == 4 and agg["anc"] == pytest.approx(np.mean([r["anc"] for r in rows]))
    assert res["scene_file"] == {"family": spec, "seeds": "0,1,2,3"}
    for w in agg["worst"]:
        assert w["replay"] == f"python -m cacda_bench.eval {spec} --seeds {w['seed']} --methods nh-orca"
    seed = 2  # one seed flown alone gives the same trial as in the family run
    assert main([spec, "--seeds", str(seed), "--methods", "nh-orca", "--out", str(tmp_path / "b"),
                 "--quiet"]) == 0
    again = json.loads((tmp_path / "b" / "results.json").read_text())["methods"]["nh-orca"]["trials"][0]
    assert again == rows[seed]
    assert main([spec, "--seeds", "2", "--write-scenes", str(tmp_path / "w")]) == 0
    written = tmp_path / "w" / "pillars-s2_v1.yaml"
    assert written.read_text() == scene_yaml(*parse(spec), 2)
