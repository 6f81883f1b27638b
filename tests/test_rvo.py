"""The ORCA core (policies/rvo.py) against pyrvo (RVO2's own code) step by step: agents only, and
agents among RVO2's Blocks example's polygon obstacles."""

from __future__ import annotations

import numpy as np
import pytest

from cacda_bench.policies.rvo import NO_POLYGONS, Polygons, holonomic_step, obstacle_lines, polygons

pyrvo = pytest.importorskip("pyrvo")

# RVO2's examples/Blocks.cpp: four squares, vertices counter-clockwise
BLOCKS = [[(-10.0, 40.0), (-40.0, 40.0), (-40.0, 10.0), (-10.0, 10.0)],
          [(10.0, 40.0), (10.0, 10.0), (40.0, 10.0), (40.0, 40.0)],
          [(10.0, -40.0), (40.0, -40.0), (40.0, -10.0), (10.0, -10.0)],
          [(-10.0, -40.0), (-10.0, -10.0), (-40.0, -10.0), (-40.0, -40.0)]]


def _compare_with_pyrvo(pos0: np.ndarray, goals: np.ndarray, steps: int, dt: float, seed: int,
                        params: tuple[float, int, float, float, float, float] = (5.0, 5, 3.0, 3.0, 0.3, 1.0),
                        obstacles: list | None = None) -> tuple[float, int]:
    """The largest |our velocity - pyrvo's| over `steps` steps, ours computed from pyrvo's own state
    each step (no drift between float32 and float64), and how many agent-steps needed LP3."""
    nd, mn, tau, tau_o, radius, vmax = params
    n = len(pos0)
    sim = pyrvo.RVOSimulator(dt, nd, mn, tau, tau_o, radius, vmax)
    for p in pos0:
        sim.add_agent(tuple(p))
    poly: Polygons = NO_POLYGONS
    if obstacles:
        for o in obstacles:
            sim.add_obstacle(o)
        sim.process_obstacles()
        poly = polygons(obstacles)
    rng = np.random.default_rng(seed)
    worst, fallbacks = 0.0, 0
    for _ in range(steps):
        P = np.array([sim.get_agent_position(i).to_tuple() for i in range(n)], float)
        V = np.array([sim.get_agent_velocity(i).to_tuple() for i in range(n)], float)
        pref = goals - P
        nr = np.linalg.norm(pref, axis=1, keepdims=True)
        pref = np.where(nr > 1, pref / np.maximum(nr, 1e-12), pref) * vmax
        pref = pref + rng.uniform(-0.01, 0.01, (n, 2))
        pref = pref.astype(np.float32).astype(float)  # what pyrvo stores
        for i in range(n):
            sim.set_agent_pref_velocity(i, tuple(pref[i]))
        mine = np.empty((n, 2))
        fallbacks += holonomic_step(P, V, pref, radius, vmax, nd, mn, tau, tau_o, dt, poly.point, poly.next,
                                    poly.previous, poly.direction, poly.convex, mine)
        sim.do_step()
        theirs = np.array([sim.get_agent_velocity(i).to_tuple() for i in range(n)], float)
        worst = max(worst, float(np.abs(mine - theirs).max()))
    return worst, fallbacks


@pytest.mark.parametrize("n", [6, 12])
def test_agents_match_pyrvo_on_a_circle(n: int) -> None:
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    pos = np.stack([4 * np.cos(a), 4 * np.sin(a)], 1)
    assert _compare_with_pyrvo(pos, -pos, 200, 0.1, 0)[0] < 1e-4  # pyrvo computes in float32


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_agents_match_pyrvo_on_random_scenarios_with_lp3(seed: int) -> None:
    rng = np.random.default_rng(seed)
    pos = rng.uniform(-4, 4, (15, 2))
    goals = rng.uniform(-4, 4, (15, 2))
    worst, fallbacks = _compare_with_pyrvo(pos, goals, 150, 0.25, seed)
    assert fallbacks > 0  # the overlapping starts exercise LP3
    assert worst < 1e-3  # LP3 in float32 there


def _blocks_agents() -> tuple[np.ndarray, np.ndarray]:
    """Blocks.cpp's 100 agents, 5 x 5 in each corner, each bound for the opposite corner."""
    pos, goals = [], []
    for i in range(5):
        for j in range(5):
            for sx, sy in ((1, 1), (-1, 1), (1, -1), (-1, -1)):
                pos.append((sx * (55.0 + i * 10.0), sy * (55.0 + j * 10.0)))
                goals.append((-sx * 75.0, -sy * 75.0))
    return np.array(pos), np.array(goals)


def test_polygon_obstacles_match_pyrvo_on_blocks() -> None:
    """Every obstacle half-plane RVO2 builds for every agent and step, ours to float32 precision
    (same count, same order), and the new velocities: dense crowds' LP3 amplifies float32 rounding
    in a handful of agent-steps (13 of 60,000 beyond 1e-3 when written), never more than 1 in 1000."""
    pos, goals = _blocks_agents()
    n = len(pos)
    # Blocks.cpp's agent defaults: neighbour distance 15, 10 neighbours, horizons 5 / 5, radius 2, speed 2
    sim = pyrvo.RVOSimulator(0.25, 15.0, 10, 5.0, 5.0, 2.0, 2.0)
    for p in pos:
        sim.add_agent(tuple(p))
    for o in BLOCKS:
        sim.add_obstacle(o)
    sim.process_obstacles()
    poly = polygons(BLOCKS)
    rng = np.random.default_rng(0)
    errs, line_err, n_lines = [], 0.0, 0
    lines = np.empty((poly.size + 1, 4))
    for _ in range(300):
        P = np.array([sim.get_agent_position(i).to_tuple() for i in range(n)], float)
        V = np.array([sim.get_agent_velocity(i).to_tuple() for i in range(n)], float)
        pref = goals - P
        nr = np.linalg.norm(pref, axis=1, keepdims=True)
        pref = 2.0 * np.where(nr > 1, pref / np.maximum(nr, 1e-12), pref) + rng.uniform(-0.01, 0.01, (n, 2))
        pref = pref.astype(np.float32).astype(float)
        for i in range(n):
            sim.set_agent_pref_velocity(i, tuple(pref[i]))
        mine = np.empty((n, 2))
        holonomic_step(P, V, pref, 2.0, 2.0, 15.0, 10, 5.0, 5.0, 0.25, poly.point, poly.next, poly.previous,
                       poly.direction, poly.convex, mine)
        sim.do_step()
        errs.append(np.abs(mine - np.array([sim.get_agent_velocity(i).to_tuple() for i in range(n)])).max(1))
        for i in range(n):
            theirs = sim.get_agent_num_orca_lines(i) - sim.get_agent_num_agent_neighbors(i)
            m = obstacle_lines(P[i], V[i], 2.0, 5.0, 2.0, poly.point, poly.next, poly.previous,
                               poly.direction, poly.convex, lines, 0)
            assert m == theirs
            for j in range(m):
                (dx, dy), (px, py) = sim.get_agent_orca_line(i, j)
                line_err = max(line_err, float(np.abs(lines[j] - (px, py, dx, dy)).max()))
                n_lines += 1
    e = np.concatenate(errs)
    assert n_lines > 20_000  # the agents pass the blocks: many edges in range
    assert line_err < 1e-4
    assert np.mean(e > 1e-3) < 1e-3 and np.quantile(e, 0.99) < 1e-4


def test_an_agent_never_enters_a_polygon_it_heads_for() -> None:
    """Straight at a square's face with the goal behind it: RVO2's local minimum, stopped at r from the
    face, never inside (the obstacle lines are hard)."""
    poly = polygons([[(-0.5, -0.5), (0.5, -0.5), (0.5, 0.5), (-0.5, 0.5)]])
    p, v, out = np.array([[-3.0, 0.01]]), np.zeros((1, 2)), np.empty((1, 2))
    for _ in range(400):
        pref = np.array([[4.0, 0.0]]) - p
        pref /= max(1.0, float(np.linalg.norm(pref)))
        holonomic_step(p, v, pref, 0.3, 1.0, 5.0, 5, 3.0, 3.0, 0.1, poly.point, poly.next, poly.previous,
                       poly.direction, poly.convex, out)
        v = out.copy()
        p = p + 0.1 * v
        assert np.isfinite(p).all()
        assert p[0, 0] <= -0.5 - 0.3 + 1e-6 or abs(p[0, 1]) >= 0.5 + 0.3 - 1e-6


def test_polygons_refuses_degenerate_obstacles() -> None:
    with pytest.raises(ValueError, match="at least 2 vertices"):
        polygons([[(0.0, 0.0)]])
    with pytest.raises(ValueError, match="coincide"):
        polygons([[(0.0, 0.0), (0.0, 0.0), (1.0, 1.0)]])
