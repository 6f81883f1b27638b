"""The obstacle clearance shaping (`python -m cacda_bench.train METHOD --clearance D`, ours): eq. 9's
neighbour shaping ln(d/d_e)·Δd applied to the nearest obstacle within D; off (the paper's reward) by
default. Invariants: off, eq. 9 is unchanged for any obstacle distance; on, closing in is penalised,
leaving is rewarded, nothing changes beyond D, a contact is R_c exactly, and a round trip nets to zero as
the steps shrink (a potential's difference); the 2-D trainer adds exactly that term for the distances its
UAVs fly, and so does the bench's env; a resume with another D trains the rest as a new stage with it (the
table of test_stage_settings.py); a bad D is refused by name."""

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

ON = RewardConfig(d_c=2.0)


@pytest.mark.parametrize("d_o", [0.6, 1.0, 1.9, 3.0, math.inf])
def test_off_the_paper_term_is_unchanged(d_o: float) -> None:
    paper = RewardConfig()
    for dn_prev, dn in ((3.0, 2.8), (2.8, 3.0), (6.0, 6.0)):
        base = collision_term(dn_prev, dn, math.inf, paper)
        assert collision_term(dn_prev, dn, d_o, paper, d_o + 0.1) == base


def test_on_approach_is_penalised_leaving_rewarded_and_nothing_beyond_the_range() -> None:
    far = math.inf  # no neighbour: only the obstacle shapes the term
    assert collision_term(far, far, 1.0, ON, 1.1) < 0.0
    assert collision_term(far, far, 1.1, ON, 1.0) > 0.0
    assert collision_term(far, far, 2.5, ON, 2.6) == 0.0
    assert collision_term(far, far, 1.0, ON, math.inf) == 0.0  # the first step has no previous distance
    assert collision_term(far, far, ON.R_s, ON, ON.R_s + 0.1) == ON.R_c
    assert collision_term(0.9, 0.9, 1.0, ON, 1.1) == ON.R_c  # a neighbour contact stays R_c


def _trip(step: float) -> tuple[float, float]:
    """The shaping summed in from the range's edge to 0.6 m and back out: (in, in + out)."""
    d = np.arange(ON.d_c, 0.6 - 1e-9, -step)
    path = np.concatenate([d, d[::-1][1:]])
    terms = [collision_term(math.inf, math.inf, b, ON, a) for a, b in itertools.pairwise(path)]
    n_in = len(d) - 1
    return float(sum(terms[:n_in])), float(sum(terms))


def test_a_round_trip_nets_to_zero_as_the_steps_shrink() -> None:
    coarse_in, coarse = _trip(0.1)
    fine_in, fine = _trip(0.01)
    # going in costs the integral of -ln(d/D) from 0.6 to D (~0.18 per metre of clearance lost here)
    D, d = ON.d_c, 0.6
    assert fine_in == pytest.approx(-(D - d + d * math.log(d / D)), rel=0.02)
    assert coarse_in < 0.0 and abs(fine) < abs(coarse) / 5


def test_the_trainer_adds_the_term_for_the_distances_it_flies() -> None:
    prev: dict[tuple[int, int], float] = {}
    shaped = 0
    for key, diff, d in sim2d_collision_terms(RewardConfig(d_c=10.0)):
        p = prev.get(key, math.inf)
        want = math.log(d / 10.0) * (p - d) if math.isfinite(p) else 0.0
        assert diff == pytest.approx(want, abs=1e-9)
        shaped += want != 0.0
        prev[key] = d
    assert shaped > 0


def test_stages_recorded_before_the_option_read_as_off() -> None:
    recorded = {"name": "stage2", "scene": "stage2", "lidar": True, "comm": True, "budget": 10}
    assert StagePlan(**recorded).clearance == 0.0  # type: ignore[arg-type]


@pytest.mark.parametrize("d_c", [0.3, 0.5, -1.0, 11.0, float("nan")])
def test_bad_clearance_is_refused_by_name(d_c: float, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(UserInputError, match=r"--clearance .*: expected 0 \(off\) or a distance"):
        Trainer(tiny_config(clearance=d_c), Path("/nonexistent/x"))
    assert train_main(["ppo-nc", "--clearance", str(d_c), "--out", "/nonexistent/x"]) == 2
    assert f"--clearance {d_c}: expected 0 (off)" in capsys.readouterr().err
    from cacda_bench import parallel_env

    with pytest.raises(UserInputError, match=r"reward d_c .*: expected 0 \(off\)"):
        parallel_env("hover", reward=RewardConfig(d_c=d_c))


def test_the_bench_env_adds_the_same_term() -> None:
    prev: dict[str, float] = {}
    shaped = 0
    for a, c_off, c_on, d in bench_collision_terms(RewardConfig(d_c=10.0)):
        p = prev.get(a, math.inf)
        want = 0.0 if c_off == RewardConfig().R_c or not math.isfinite(p) else math.log(d / 10.0) * (p - d)
        assert c_on - c_off == pytest.approx(want, abs=1e-9)
        shaped += want != 0.0
        prev[a] = d
    assert shaped > 0
