"""The obstacle proximity penalty (`python -m cacda_bench.train METHOD --proximity K D`, ours): −K at contact
falling linearly to 0 at D m from the nearest obstacle, every step; off (the paper's reward) by default.
Invariants: off, eq. 9 is unchanged for any obstacle distance; on, the penalty grows as the obstacle nears
and is never positive, nothing beyond D, a contact is R_c exactly, and a round trip costs twice the way in
(not refunded, unlike --clearance); the 2-D trainer and the bench's env each add exactly that term for the
distances they fly; a resume with another setting trains the rest as a new stage with it (the table of
test_stage_settings.py); bad settings are refused by name."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from cacda_bench.errors import UserInputError
from cacda_bench.task.reward import RewardConfig, collision_term
from cacda_bench.train.__main__ import main as train_main
from cacda_bench.train.trainer import StagePlan, Trainer
from tests.tiny import bench_collision_terms, sim2d_collision_terms, tiny_config

ON = RewardConfig(k_p=0.2, d_p=1.5)
FAR = math.inf  # no neighbour: only the obstacle shapes the term


def _penalty(d: float, cfg: RewardConfig) -> float:
    """What the term should be (no neighbour), from its definition."""
    return -cfg.k_p * (cfg.d_p - d) / (cfg.d_p - cfg.R_s) if cfg.R_s < d < cfg.d_p else 0.0


@pytest.mark.parametrize("d_o", [0.6, 1.0, 1.4, 3.0, math.inf])
def test_off_the_paper_term_is_unchanged(d_o: float) -> None:
    paper = RewardConfig()
    for dn_prev, dn in ((3.0, 2.8), (2.8, 3.0), (6.0, 6.0)):
        assert collision_term(dn_prev, dn, d_o, paper, d_o + 0.1) == collision_term(dn_prev, dn, math.inf,
                                                                                    paper)


def test_on_it_grows_as_the_obstacle_nears_and_stops_at_the_range() -> None:
    d = np.linspace(ON.R_s + 1e-6, 3.0, 200)
    r = np.array([collision_term(FAR, FAR, x, ON) for x in d])
    assert np.all(r <= 0.0) and np.all(np.diff(r) >= 0.0)  # never a reward, weaker with distance
    assert r[0] == pytest.approx(-ON.k_p, rel=1e-4)  # K at contact
    assert np.all(r[d >= ON.d_p] == 0.0) and np.all(r[d < ON.d_p] < 0.0)
    mid = (ON.R_s + ON.d_p) / 2
    assert collision_term(FAR, FAR, mid, ON) == pytest.approx(-ON.k_p / 2)  # linear
    assert collision_term(FAR, FAR, ON.R_s, ON) == ON.R_c  # a contact stays R_c
    assert collision_term(0.9, 0.9, 1.0, ON) == ON.R_c  # so does a neighbour's
    # beside eq. 9's neighbour shaping, it adds
    both = collision_term(3.0, 2.8, 1.0, ON, 1.1)
    assert both == pytest.approx(collision_term(3.0, 2.8, 1.0, RewardConfig(), 1.1) + _penalty(1.0, ON))


def test_a_round_trip_costs_twice_the_way_in() -> None:
    d = np.arange(ON.d_p, 0.6 - 1e-9, -0.05)
    path = np.concatenate([d, d[::-1][1:]])
    terms = [collision_term(FAR, FAR, b, ON, a) for a, b in itertools.pairwise(path)]
    n_in = len(d) - 1
    way_in = sum(terms[:n_in])
    assert way_in < 0.0
    assert sum(terms) == pytest.approx(2 * way_in - _penalty(0.6, ON))  # the turning point counted once


def test_the_trainer_adds_the_term_for_the_distances_it_flies() -> None:
    wide = RewardConfig(k_p=0.5, d_p=10.0)
    penalised = 0
    for _, diff, d in sim2d_collision_terms(wide):
        assert diff == pytest.approx(_penalty(d, wide), abs=1e-9)
        penalised += diff < 0.0
    assert penalised > 0


def test_stages_recorded_before_the_option_read_as_off() -> None:
    recorded = {"name": "stage2", "scene": "stage2", "lidar": True, "comm": True, "budget": 10}
    assert StagePlan(**recorded).proximity == (0.0, 0.0)  # type: ignore[arg-type]


@pytest.mark.parametrize(("k", "d", "problem"), [(-0.1, 1.5, "penalty per step K"),
                                                 (20.0, 1.5, "penalty per step K"), (0.1, 0.5, "range D"),
                                                 (0.1, 11.0, "range D"), (float("nan"), 1.5, "finite")])
def test_bad_proximity_is_refused_by_name(k: float, d: float, problem: str,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(UserInputError, match=f"--proximity .*{problem}"):
        Trainer(tiny_config(proximity=(k, d)), Path("/nonexistent/x"))
    assert train_main(["ppo-nc", "--proximity", str(k), str(d), "--out", "/nonexistent/x"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: --proximity") and problem in err
    from cacda_bench import parallel_env

    with pytest.raises(UserInputError, match=f"reward k_p d_p .*{problem}"):
        parallel_env("hover", reward=RewardConfig(k_p=k, d_p=d))


def test_the_bench_env_adds_the_same_term() -> None:
    wide = RewardConfig(k_p=0.5, d_p=10.0)
    penalised = 0
    for _, c_off, c_on, d in bench_collision_terms(wide):
        want = 0.0 if c_off == RewardConfig().R_c else _penalty(d, wide)
        assert c_on - c_off == pytest.approx(want, abs=1e-9)
        penalised += want != 0.0
    assert penalised > 0
