"""Scattered fields (`python -m cacda_bench.train METHOD --random-obstacles --scatter-obstacles`, ours):
every reset draws the random field's obstacles about places uniform over the disc the UAVs cross
(SCATTER_REACH of the goals' mean distance from their centre) instead of about stage 2's rings, so
obstacles stand beside the paths and near their ends; every start and goal stays clear of them; the
goal obstacles and the fixed-place fields are drawn as before; scattering without random fields is
refused by name. (The draws resume exactly: test_goal_obstacles.py; a resume that adds it trains on
as a new stage: test_random_obstacles.py.)"""

from __future__ import annotations

import numpy as np
import pytest

from cacda_bench.errors import UserInputError
from cacda_bench.model.geometry import FootprintSet
from cacda_bench.train.__main__ import main as train_main
from cacda_bench.train.obstacles import JITTER, centres
from cacda_bench.train.sim2d import LAYOUT_CLEARANCE, SCATTER_REACH, Sim2D, Sim2DConfig


def _sim(**kw: object) -> Sim2D:
    cfg = dict(scene="stage2", n_envs=2, rotate=True, shift=5.0, random_obstacles=True, goal_obstacles=3,
               scatter_obstacles=True, seed=7) | kw
    return Sim2D(Sim2DConfig(**cfg))  # type: ignore[arg-type]


def _field_radii(sim: Sim2D, resets: int, about_goals: bool) -> np.ndarray:
    """Each present field obstacle's centre's distance from its layout's goals' centre (`about_goals`)
    or from the scene's origin, about which the placed fields stay (the shift moves only the UAVs), over
    `resets`."""
    n_field = sim.footprints.size
    out = []
    for k in range(resets):
        e = k % sim.E
        sim.reset_env(e)
        centre = sim.env_goals[e].mean(axis=0) if about_goals else np.zeros(2)
        shapes = [sh for sh, p in zip(sim.obstacles.footprints(e), np.flatnonzero(sim.obstacles.present(e)),
                                      strict=True) if p < n_field]
        out.extend(np.hypot(*(centres(FootprintSet(shapes)) - centre).T))
    return np.array(out)


def test_scattered_obstacles_fill_the_disc_the_uavs_cross_where_placed_ones_keep_to_the_rings() -> None:
    scattered = _sim()
    goals = scattered.goals
    reach = SCATTER_REACH * float(np.mean(np.hypot(*(goals - goals.mean(axis=0)).T)))
    rings = float(np.max(np.hypot(*centres(scattered.footprints).T))) + JITTER  # where placed ones stay
    r_scatter = _field_radii(scattered, 60, about_goals=True)
    r_placed = _field_radii(_sim(scatter_obstacles=False), 60, about_goals=False)
    # a polygon's vertex mean lies within its circumradius of the place it was drawn about
    assert r_scatter.max() <= reach + JITTER + 2.0
    assert r_placed.max() <= rings + 2.0
    # uniform over the disc: the share beyond the rings is about 1 - (rings / reach)^2, none placed
    beyond = float(np.mean(r_scatter > rings + 2.0))
    assert beyond > 0.5 * (1.0 - ((rings + 2.0) / reach) ** 2)
    assert np.mean(r_placed > rings + 2.0) == 0.0


def test_every_start_and_goal_keeps_clear_of_the_scattered_field_and_the_goal_obstacles() -> None:
    sim = _sim()
    for k in range(40):
        e = k % 2
        sim.reset_env(e)
        fs = FootprintSet(sim.obstacles.footprints(e))
        ends = np.vstack([sim.pos[e], sim.env_goals[e]])  # just reset: every UAV at its start
        assert fs.distances(ends).min() >= LAYOUT_CLEARANCE - 1e-9
        assert sim.obstacles.present(e)[sim.footprints.size:].all()  # the goal obstacles: none left out


def test_scattering_without_random_fields_is_refused_by_name(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(UserInputError, match="scattered obstacles: only with random obstacle fields"):
        _sim(random_obstacles=False, goal_obstacles=0)
    assert train_main(["ppo-nc", "--scatter-obstacles", "--out", "/nonexistent/x"]) == 2
    err = capsys.readouterr().err
    assert "--scatter-obstacles: only with random obstacle fields (--random-obstacles)" in err
