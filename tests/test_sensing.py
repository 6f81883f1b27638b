"""LiDAR, communication, collision events and metrics: analytic cases and equivalences."""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from cacda_bench.eval.metrics import jerk_series, trial_metrics
from cacda_bench.model.scene import available_scenes, load_scene
from cacda_bench.sensors.comm import CommConfig, NeighborComm
from cacda_bench.sensors.lidar import DECIMATION, RAW_BEAMS, Lidar, beam_angles, policy_beam_angles
from cacda_bench.sim.bench import Bench, BenchConfig
from cacda_bench.sim.collisions import CollisionMonitor
from cacda_bench.sim.world import Sim
from tests.conftest import fly

ANALYTIC = """name: probe
version: 1
vehicle: iris
altitude: 2.0
time_limit: 10.0
uavs:
  - {start: [0.0, 0.0], goal: [1.0, 0.0], yaw: 0.0}
obstacles:
  - {polygon: [[4.0, -2.0], [4.4, -2.0], [4.4, 2.0], [4.0, 2.0]], height: 3.0}
  - {circle: {center: [0.0, 3.0], radius: 0.5}, height: 3.0}
"""


def _scan(sim: Sim) -> np.ndarray:
    lidar = Lidar(sim.model, sim.vehicle, sim.n)
    mujoco.mj_kinematics(sim.model, sim.data)
    return lidar.readings(lidar.raw(sim.data), None)


def test_lidar_reads_analytic_distances_to_a_wall_and_a_cylinder(tmp_path: Path) -> None:
    f = tmp_path / "probe_v1.yaml"
    f.write_text(ANALYTIC)
    sim = Sim(load_scene(f))
    r = _scan(sim)[0].astype(float)
    th = beam_angles()
    wall = np.abs(th) < math.atan2(2.0, 4.0) - 1e-3
    assert r[wall] == pytest.approx(4.0 / np.cos(th[wall]), abs=1e-5)  # float32 readings
    # cylinder at distance 3 on the left: t = d cos(a) - sqrt(r^2 - d^2 sin^2(a)), a = th - 90 deg
    a = th - math.pi / 2
    hit = (np.abs(3.0 * np.sin(a)) < 0.5 - 1e-3) & (np.cos(a) > 0.0)
    expected = 3.0 * np.cos(a[hit]) - np.sqrt(0.25 - (3.0 * np.sin(a[hit])) ** 2)
    assert r[hit] == pytest.approx(expected, abs=1e-5)
    assert np.all(r[~(wall | hit) & (np.abs(th) > 0.6) & (np.abs(a) > 0.3)] == 5.0)


def test_own_body_is_never_hit() -> None:
    sim = Sim("hover")
    assert np.all(_scan(sim) == 5.0)  # an empty world: every beam reads the maximum range
    fly(sim, lambda t: (1.0, 0.8), 3.0, record_every=25)  # tilted and turning
    assert np.all(_scan(sim) == 5.0)


@pytest.mark.parametrize("name", available_scenes())
def test_nothing_reads_closer_than_the_nearest_neighbour_hull(name: str) -> None:
    assert _scan(Sim(name)).min() >= 0.5


@pytest.mark.parametrize("name", available_scenes())
def test_batched_path_equals_the_rangefinders(name: str) -> None:
    ref, fast = Sim(name, rangefinders=True), Sim(name)
    for t_end in (0.0, 2.0):
        if t_end:
            for s in (ref, fast):
                fly(s, lambda t: (1.0, 0.4), t_end, record_every=25)
        assert np.array_equal(ref.data.qpos, fast.data.qpos)
        lr, lf = Lidar(ref.model, ref.vehicle, ref.n), Lidar(fast.model, fast.vehicle, fast.n)
        mujoco.mj_kinematics(fast.model, fast.data)
        rf = lr.rangefinders(ref.data)
        got = lf.raw(fast.data)
        # mj_multiRay's cutoff culls whole geoms, so a hit just past 5 m can survive: compare
        # within range (beyond it both read the maximum)
        def within(r: np.ndarray) -> np.ndarray:
            return np.where((r < 0) | (r > 5.0), -1.0, r)
        assert within(got) == pytest.approx(within(rf), abs=1e-9)
        assert np.sum(within(rf) > 0) == np.sum(within(got) > 0)


def _hard_poses(sim: Sim, rng: np.random.Generator) -> None:
    """Every UAV near an obstacle or another UAV (touching included), tilted up to 0.6 rad,
    at 0.2-3 m above the ground, at a random heading."""
    centres = [np.asarray(o.shape.center if hasattr(o.shape, "center") else np.mean(o.shape.vertices, axis=0))
               for o in sim.scene.obstacles] + [np.asarray(u.start) for u in sim.scene.uavs]
    for i in range(sim.n):
        c = centres[rng.integers(len(centres))]
        a, r = rng.uniform(-math.pi, math.pi), rng.uniform(0.2, 3.0)
        roll, pitch, yaw = rng.uniform(-0.6, 0.6), rng.uniform(-0.6, 0.6), rng.uniform(-math.pi, math.pi)
        q = np.empty(4)
        mujoco.mju_euler2Quat(q, np.array([roll, pitch, yaw]), "xyz")
        qa = sim.I[i, 0]
        sim.data.qpos[qa:qa + 3] = (c[0] + r * math.cos(a), c[1] + r * math.sin(a), rng.uniform(0.2, 3.0))
        sim.data.qpos[qa + 3:qa + 7] = q


@pytest.mark.parametrize("name", available_scenes())
def test_compiled_caster_equals_the_rangefinders_at_hard_poses(name: str) -> None:
    """Tilted rings (the ground in view), rings against obstacles and hulls, geoms behind the
    ring, and the decimated beams: the compiled caster reads what the rangefinders read."""
    ref, fast = Sim(name, rangefinders=True), Sim(name)
    lr, lf = Lidar(ref.model, ref.vehicle, ref.n), Lidar(fast.model, fast.vehicle, fast.n)
    rng = np.random.default_rng(7)
    seen = 0
    for _ in range(5):
        _hard_poses(fast, rng)
        ref.data.qpos[:] = fast.data.qpos
        mujoco.mj_kinematics(fast.model, fast.data)
        want = lr.rangefinders(ref.data)
        want = np.where((want < 0) | (want > 5.0), -1.0, want)
        assert lf.raw(fast.data) == pytest.approx(want, abs=1e-9)
        assert lf.raw(fast.data, DECIMATION) == pytest.approx(want[:, DECIMATION], abs=1e-9)
        assert lf.raw(fast.data) == pytest.approx(
            np.where((r := lf.raw_multiray(fast.data)) > 5.0, -1.0, r), abs=1e-9)
        seen += int(np.sum(want > 0))
    assert seen > 1000  # the poses do see obstacles, hulls and the ground


def test_downsampling_is_decimation() -> None:
    assert len(DECIMATION) == 512 and DECIMATION[-1] == RAW_BEAMS - 3
    assert policy_beam_angles()[0] == pytest.approx(-math.radians(135))
    assert np.diff(policy_beam_angles()) == pytest.approx(np.full(511, math.radians(270 / 512)))


def test_scans_are_due_every_25ms() -> None:
    b = Bench("hover")
    steps = b._scan_steps(0, 250)
    assert len(steps) == 40 and steps[-1] == 250
    times = np.array(steps) * 0.004
    assert np.abs(times - 0.025 * np.arange(1, 41)).max() <= 0.002 + 1e-12


def test_comm_observes_the_nearest_neighbour_in_the_body_frame() -> None:
    c = NeighborComm(3)
    xy = np.array([[0.0, 0.0], [3.0, 4.0], [0.0, -2.0]])
    rng = np.random.default_rng(0)
    c.broadcast(0.0, xy, xy, rng)
    c.deliver(0.0)
    rel, ok = c.observe(0, xy[0], math.pi / 2)  # facing north: the neighbour south is behind
    assert ok and rel == pytest.approx([-2.0, 0.0])


def test_comm_latency_drop_and_range() -> None:
    xy = np.array([[0.0, 0.0], [3.0, 0.0]])
    rng = np.random.default_rng(0)
    c = NeighborComm(2, CommConfig(latency_s=0.2))
    c.broadcast(0.0, xy, xy, rng)
    c.deliver(0.1)
    assert not c.observe(0, xy[0], 0.0)[1]
    c.deliver(0.2)
    assert c.observe(0, xy[0], 0.0)[0] == pytest.approx([3.0, 0.0])
    lost = NeighborComm(2, CommConfig(drop_prob=1.0))
    lost.broadcast(0.0, xy, xy, rng)
    lost.deliver(1.0)
    assert not lost.observe(0, xy[0], 0.0)[1] and lost.dropped == 2
    far = NeighborComm(2, CommConfig(range_m=2.0))
    far.broadcast(0.0, xy, xy, rng)
    far.deliver(1.0)
    assert not far.observe(0, xy[0], 0.0)[1]


def test_comm_drops_by_one_draw_per_message_in_range_in_sender_receiver_order() -> None:
    # four UAVs on a line 1.5 m apart, range 2 m: each hears only its neighbours on the line
    xy = np.array([[0.0, 0.0], [1.5, 0.0], [3.0, 0.0], [4.5, 0.0]])
    c = NeighborComm(4, CommConfig(range_m=2.0, drop_prob=0.5, latency_s=0.1))
    c.broadcast(0.0, xy, xy, np.random.default_rng(7))
    in_range = [(s, r) for s in range(4) for r in range(4) if s != r and abs(s - r) == 1]
    draws = np.random.default_rng(7).random(len(in_range))
    kept = {sr for sr, u in zip(in_range, draws, strict=True) if u >= 0.5}
    assert 0 < len(kept) < len(in_range)  # this seed keeps some and loses some
    assert (c.sent, c.dropped) == (12, 12 - len(kept))
    c.deliver(0.05)  # in flight
    assert np.isnan(c.latest).all()
    c.deliver(0.1)
    heard = {(s, r) for r in range(4) for s in range(4) if not np.isnan(c.latest[r, s, 0])}
    assert heard == kept
    assert all(np.array_equal(c.latest[r, s], xy[s]) for s, r in kept)


def test_bench_neighbor_observation_matches_true_positions() -> None:
    b = Bench("scene1")
    act = np.stack([np.linspace(0.4, 1.0, 6), np.linspace(-0.3, 0.3, 6)], axis=1)  # break symmetry
    for _ in range(20):
        b.step(act)
    pos, yaw = b.sim.positions()[:, :2], b.sim.yaws()
    for i in range(b.n):
        rel = pos - pos[i]
        d = np.hypot(*rel.T)
        d[i] = np.inf
        j = int(np.argmin(d))
        c, s = math.cos(yaw[i]), math.sin(yaw[i])
        expect = [c * rel[j, 0] + s * rel[j, 1], -s * rel[j, 0] + c * rel[j, 1]]
        # the broadcast is up to one policy period old (10 Hz) and carries 1 mm mocap noise
        assert b.observation(i)["neighbor"] == pytest.approx(expect, abs=0.15)


def _pass(offset: float, linger: int = 0) -> CollisionMonitor:
    """Two UAVs approach head-on on parallel lines `offset` apart, at 1 m/s each, 50 Hz."""
    scene = load_scene("scene1")
    m = CollisionMonitor(scene)
    far = np.array([[100.0 + 3 * k, 100.0] for k in range(scene.n_uavs)])
    xs = list(np.arange(-3.0, 0.0, 0.02)) + [0.0] * linger + list(np.arange(0.0, 3.0, 0.02))
    for k, x in enumerate(xs):
        xy = far.copy()
        xy[0] = (x, 0.0)
        xy[1] = (-x, offset)
        m.update(k * 0.02, xy, np.zeros((0, 2)), np.zeros(6, bool), np.zeros(6, bool))
    return m


def test_collision_events_on_constructed_encounters() -> None:
    assert _pass(1.1).counts()["uav_uav"] == 0
    assert _pass(0.9).counts()["uav_uav"] == 1
    assert _pass(0.9, linger=200).counts()["uav_uav"] == 1
    assert _pass(0.9).min_separation == pytest.approx(0.9)


def test_obstacle_events_count_entries() -> None:
    scene = load_scene("scene2")
    m = CollisionMonitor(scene)
    c = np.array(scene.obstacles[1].shape.center)  # disc of radius 0.6
    far = np.array([[100.0 + 3 * k, 100.0] for k in range(6)])
    dyn = np.array([[50.0, 50.0]])
    for k, dx in enumerate([2.0, 1.05, 1.0, 2.0, 1.0]):
        xy = far.copy()
        xy[0] = c + np.array([dx, 0.0])
        m.update(0.02 * k, xy, dyn, np.zeros(6, bool), np.zeros(6, bool))
    assert m.counts()["uav_obstacle"] == 2  # entered at 1.05 m (0.45 m from the surface), re-entered


def test_jerk_of_a_known_polynomial() -> None:
    t = np.arange(0.0, 5.0, 0.1)
    p = np.stack([0.3 * t**3 + t, -0.1 * t**3, 2.0 + 0.05 * t**3 - t**2], axis=1)
    j = jerk_series(p, 10.0)  # d³/dt³ = (1.8, -0.6, 0.3), constant
    assert j == pytest.approx(np.full(len(t) - 3, math.sqrt(1.8**2 + 0.6**2 + 0.3**2)), rel=1e-8)
    assert jerk_series(p[:, :2], 10.0) == pytest.approx(np.full(len(t) - 3, math.hypot(1.8, 0.6)), rel=1e-8)


def test_trial_jerk_is_horizontal_at_50_hz_with_the_3d_and_10_hz_beside() -> None:
    rate = 50.0
    t = np.arange(0.0, 6.0, 1 / rate)
    one = np.stack([0.3 * t**3, 0 * t, 2.0 + 0.05 * t**3], axis=1)  # jerk (1.8, 0, 0.3)
    m = trial_metrics(one[:, None], rate, np.array([np.nan]), np.array([[0.0, 0]]), np.array([[9.0, 0]]),
                      0, 0, 0, np.inf)
    assert m.jerk == pytest.approx(1.8, rel=1e-6)
    assert m.jerk_3d == pytest.approx(math.hypot(1.8, 0.3), rel=1e-6)
    assert m.jerk_xy == pytest.approx(1.8, rel=1e-6)
    # a 5 Hz wobble of 1 mm, which a 10 Hz sampling aliases away and 50 Hz sees: (2 pi 5)^3 * 1e-3 * 2/pi
    wobble = one + np.stack([1e-3 * np.sin(2 * np.pi * 5 * t), 0 * t, 0 * t], axis=1)
    w = trial_metrics(wobble[:, None], rate, np.array([np.nan]), np.array([[0.0, 0]]), np.array([[9.0, 0]]),
                      0, 0, 0, np.inf)
    assert w.jerk_xy == pytest.approx(m.jerk_xy, abs=1e-6)
    assert w.jerk > m.jerk + 1.0


def test_trial_metrics_report_non_arrivals() -> None:
    rate = 50.0
    t = np.arange(0.0, 10.0, 1 / rate)
    tracks = np.stack([np.stack([t, 0 * t], 1), np.stack([0 * t, 0 * t + 5], 1)], axis=1)
    m = trial_metrics(tracks, rate, np.array([4.0, np.nan]), np.array([[0.0, 0], [0, 5]]),
                      np.array([[4.0, 0], [9, 5]]), 1, 0, 0, 5.0)
    assert m.success_rate == 0.5 and m.time == 4.0 and m.anc == 1
    assert m.path_length_ratio == pytest.approx(1.0, abs=0.01)
    assert m.jerk == pytest.approx(0.0, abs=1e-6)


def test_full_scan_rate_hands_every_scan_to_listeners() -> None:
    from cacda_bench.sim.bench import BenchListener

    seen: list[float] = []

    class Scans(BenchListener):
        def on_scan(self, bench: Bench, t: float, readings: np.ndarray) -> None:
            seen.append(t)

    b = Bench("hover", BenchConfig(full_scan_rate=True))
    b.listeners.append(Scans())
    for _ in range(10):
        b.step(np.zeros((1, 2)))
    assert len(seen) == 40


def test_beam_noise_is_a_function_of_seed_scan_uav_and_beam() -> None:
    """N(0, 20 mm) on hits, misses read 5 m; a decimated scan reads the full scan's beams; the
    same (seed, scan) gives the same noise, another scan or seed independent noise."""
    sim = Sim("scene2")
    lidar = Lidar(sim.model, sim.vehicle, sim.n)
    rng = np.random.default_rng(0)
    raw = rng.uniform(0.5, 4.5, (sim.n, RAW_BEAMS))
    raw[:, ::7] = -1.0  # misses
    a = lidar.readings(raw, (3, 17)).astype(float)
    hit = raw >= 0
    e = (a - raw)[hit]
    assert abs(e.mean()) < 0.001 and abs(e.std() - 0.02) < 0.001
    assert np.all(a[~hit] == 5.0)
    decimated = lidar.readings(raw[:, DECIMATION], (3, 17), DECIMATION)
    assert np.array_equal(decimated, a[:, DECIMATION].astype(np.float32))
    assert np.array_equal(lidar.readings(raw, (3, 17)), a.astype(np.float32))
    for other in ((3, 18), (4, 17)):
        e2 = (lidar.readings(raw, other).astype(float) - raw)[hit]
        assert abs(np.corrcoef(e, e2)[0, 1]) < 0.05
    assert np.array_equal(lidar.readings(raw, None), np.where(hit, raw, 5.0).astype(np.float32))
