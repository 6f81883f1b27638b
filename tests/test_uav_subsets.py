"""Sparse crossings (`Sim2DConfig.uavs`, `python -m cacda_bench.train cacda-crl --stage2-rehearsal N
--rehearsal-uavs LO HI`): every reset keeps a random LO..HI of the scene's UAVs and parks the others out
of sight; the absent never act, are never seen or counted, the draws are fresh per reset and resume
exactly, every UAV flying draws nothing, and bad values are refused by name (the rehearsal's flag:
tests/test_rehearsal.py)."""

from __future__ import annotations

import numpy as np
import pytest

from cacda_bench.errors import UserInputError
from cacda_bench.task.observation import LIDAR_RANGE
from cacda_bench.train.sim2d import ABSENT, ACTIVE, PARK, Sim2D, Sim2DConfig
from cacda_bench.train.trainer import evaluate_policy


def _sim(uavs: tuple[int, int] | None, n_envs: int = 6, **kw: object) -> Sim2D:
    return Sim2D(Sim2DConfig(scene="stage1", n_envs=n_envs, lidar=True, max_steps=30, uavs=uavs,
                             **kw))  # type: ignore[arg-type]


def _fly(sim: Sim2D, steps: int) -> None:
    """Straight ahead at 0.5 m/s with a slight turn; resets whole environments as the trainer does."""
    for _ in range(steps):
        sim.step(np.tile([0.5, 0.1], (sim.E, sim.N, 1)))
        for e in np.flatnonzero(sim.finished()):
            sim.reset_env(int(e))


def test_each_reset_keeps_a_fresh_subset_of_the_drawn_size_and_parks_the_rest() -> None:
    sim = _sim((3, 6))
    kept: set[tuple[int, ...]] = set()
    sizes: set[int] = set()
    for _ in range(5):
        for e in range(sim.E):
            sim.reset_env(e)
            flying = np.flatnonzero(sim.status[e] == ACTIVE)
            assert 3 <= len(flying) <= 6
            kept.add(tuple(flying))
            sizes.add(len(flying))
            absent = sim.status[e] == ABSENT
            assert np.all(sim.status[e][~absent] == ACTIVE)
            np.testing.assert_array_equal(sim.pos[e, ~absent], sim.starts[~absent])  # where they start
            assert np.all(sim.pos[e, absent] >= PARK)
    assert len(kept) > 20 and sizes == {3, 4, 5, 6}  # 30 resets: fresh subsets of every size


def test_the_absent_never_move_and_are_neither_seen_nor_a_neighbour() -> None:
    # stage 1's crossing at 0.2 of its size: 1.9 m between neighbours, so with all 12 every UAV sees others
    kw = dict(scale=(0.2, 0.2), visibility="full")
    sim, full = _sim((2, 2), n_envs=12, **kw), _sim(None, n_envs=12, **kw)
    assert np.all(full.lidar[:, :, -1].min(axis=2) < LIDAR_RANGE)
    ob = sim.observation()
    seen = unseen = 0
    for e in range(sim.E):
        i, j = np.flatnonzero(sim.status[e] == ACTIVE)
        for a, b in ((i, j), (j, i)):
            d = float(np.hypot(*(sim.pos[e, b] - sim.pos[e, a])))
            # the neighbour is the other flying UAV; the scan has a return where it is well in range,
            # none where it is well out of range (its hull is ~0.2 m across: 5.1 m is either)
            assert np.hypot(*ob["neighbor"][e, a]) == pytest.approx(d)
            if d < LIDAR_RANGE - 0.5:
                assert sim.lidar[e, a, -1].min() < LIDAR_RANGE
                seen += 1
            elif d > LIDAR_RANGE + 0.5:
                assert np.all(sim.lidar[e, a, -1] == LIDAR_RANGE)
                unseen += 1
    assert seen and unseen  # both cases met
    parked = sim.pos[sim.status == ABSENT].copy()
    for _ in range(5):
        sim.step(np.tile([1.0, 0.5], (sim.E, sim.N, 1)))
    np.testing.assert_array_equal(sim.pos[sim.status == ABSENT], parked)


def test_every_uav_flying_draws_nothing_and_flies_as_before() -> None:
    a, b = _sim(None), _sim((12, 12))
    _fly(a, 60)
    _fly(b, 60)
    for k in ("pos", "yaw", "vel", "status", "lidar"):
        np.testing.assert_array_equal(getattr(a, k), getattr(b, k))
    assert b.uav_rng.bit_generator.state == _sim(None).uav_rng.bit_generator.state


def test_rates_count_the_flying_uavs_only() -> None:
    from cacda_bench.policies.network import ActorCritic

    m = ActorCritic(lidar=True, sigma=0.3)
    r = evaluate_policy(m, "stage1", lidar=True, comm=True, n_envs=3, max_steps=20, uavs=(3, 3))
    # of the 3 x 3 flying, not of 3 x 12 (counting the absent, the rates would sum to 0.25)
    assert r["success_rate"] + r["collision_rate"] + r["timeout_rate"] == pytest.approx(1.0)


def test_a_subset_run_resumes_exactly() -> None:
    a = _sim((3, 8))
    _fly(a, 45)
    b = _sim((3, 8))
    _fly(b, 20)
    c = _sim((3, 8))
    c.load_state_dict(b.state_dict())
    _fly(c, 25)
    for k in ("pos", "status", "env_goals", "lidar"):
        np.testing.assert_array_equal(getattr(a, k), getattr(c, k))
    assert a.uav_rng.bit_generator.state == c.uav_rng.bit_generator.state


@pytest.mark.parametrize("uavs", [(1, 3), (4, 3), (5, 13), (0, 0)])
def test_bad_subsets_are_refused_by_name(uavs: tuple[int, int]) -> None:
    with pytest.raises(UserInputError, match=rf"stage1_v1: uavs {uavs[0]} {uavs[1]}: expected whole numbers "
                                             r"2 <= LO <= HI <= 12"):
        _sim(uavs)
