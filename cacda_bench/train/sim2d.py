"""A vectorized 2-D Stage-like simulator: many environments x the scene's UAVs, compiled.

Shared with the bench (so that what is learned here is what is flown there):
- the scene files (starts, goals, obstacle footprints, and dynamic obstacles as discs that move
  by model.scene.DynamicObstacle's law from each episode's start: train/obstacles.py's Movers);
- the LiDAR geometry: the 512 decimated beams of the UST-05LX ring (sensors.lidar), 270°,
  5 m, 3 frames stacked oldest first; other UAVs appear as the 0.47 m square hull of the iris
  (the only part of a level UAV the bench's ring plane cuts), turned by their heading;
- the communication observation (nearest UAV's relative position, body frame) and eq. 5's
  layout; the collision definition of eq. 9 (R_s = 0.5 m); the reward terms (task.reward).
Kinematics: the unicycle of eq. 4 at the policy period, with the bench's measured response as
first-order lags on the speed and the yaw rate (train/measured/lag.json:
τ_v ≈ 0.69 s, τ_w ≈ 0.14 s) so the policy learns the vehicle it will fly. `motion="world_lag"`
instead lags the world-frame velocity behind the body-frame setpoint [vx, 0] rotated by the yaw, as
PX4's velocity loop does: in turns the course lags the heading and the vehicle slides outward
(median 15° on the bench); over a 2 s open-loop horizon it predicts the bench's position to 0.04 m
against the unicycle's 0.21 m (experiments/transfer_lag/turn.md). Older runs trained
with the unicycle.

Perception of other UAVs: `visibility="full"` (older runs) draws every other UAV as an
infinitely tall square, seen whenever a beam crosses it. On the bench the ring is a plane through
the LiDAR mount, tilted with the body, and it hits another UAV only where the plane cuts that UAV's
hull (±0.055 m about its centre): in flight it misses 36-38 % of the trainer's UAV returns
(experiments/transfer_gap/lidar_in_flight.md). `visibility="ring"` models that from the bench's
own statistics (train/measured/visibility.json, `visibility.py`): each UAV's altitude
error follows the AR(2) process fitted to the height PID's response to §4.1's noise (2.4 cm std,
correlated over ~1 s), each ring is tilted by n = (alpha a + beta v) / g from the UAV's 2-D
acceleration and velocity (fit R² 0.98; plus the residual as white noise), and a beam's hit on
another UAV at range t in direction u counts only if the ring's height there, z_i + h_ring - t n·u,
lies within that UAV's hull, |... - z_j| <= h_hull. Obstacles are tall: unaffected.

Episode rules (ours; the paper is silent): per-UAV episodes end on arrival (‖p − g‖ < d_g) or
on an eq. 9 collision, both terminal; an arrived UAV stays at its goal, as a static body seen by
the others' LiDAR and communication (as an arrived UAV hovers at its goal on the bench); a collided
UAV leaves the environment until it resets (Long et al. reset a crashed robot at once; left in place,
wrecks at the swap's centre made every later UAV collide, which collapsed a stage-1 policy that had
reached 100 % success, measured at 1.2 M samples with network version 2); the
environment resets all its UAVs to Table 3's starts when every UAV has finished or after
`max_steps` (1000 steps = 100 s: Table 3's 33 m legs need ~40-60 s with exploration noise,
../shared/reference/training_notes.md), where the live UAVs are truncated (bootstrapped, not
terminal). Whole-environment resets keep Table 3's fixed starts and goals, as the paper trains,
unless `scale` = (lo, hi) asks otherwise (ours; obstacle-free scenes only): then every reset of an
environment scales the scene's starts and goals about the origin by one factor drawn from
U(lo, hi), so a crossing is flown at many sizes (Table 3's 18 m circle never brings the close,
sudden encounters of the evaluation's 6 m scene 1; experiments/transfer_gap/stage1_on_bench.md),
or `rotate` (ours): every reset turns the starts, goals and start headings about the origin by one
angle drawn from U(0, 2 pi) while the obstacles stay, so the obstacle field meets the UAVs from a new
direction each episode (stage-2 actors trained in the fixed layout fail in it turned by 7.5-15 deg:
experiments/transfer_gap/obstacle_hits.md), and `shift` = D (ours): every reset also moves the starts
and goals by one vector drawn uniformly from the disc of radius D m, so the paths meet the obstacles
off the field's diameters and the UAVs' common crossing point leaves the central disc (a turn alone
keeps every straight path through the centre: scenes 2-3's obstacles beside paths and goals are never
met), and `random_obstacles` (ours): every reset also leaves each obstacle out or gives it a new random
shape about its jittered place (train/obstacles.py), so that neither the field nor its two shapes
(discs and squares) can be learned by heart, and some crossings happen in the open, and
`moving_obstacles` = K (ours): every reset also draws K discs that cross the UAVs' field on straight
lines at up to 1 m/s (train/obstacles.py's Movers), as scenes 2-3's cylinders do, and
`goal_obstacles` = K (ours, with random fields): every reset also puts K more random shapes 2-6 m
before random UAVs' goals (GOAL_OBSTACLE_DIST, within GOAL_OBSTACLE_SPREAD of the way back to the
start), as scenes 2-3 have obstacles 1.7-5 m from their goals where the random fields, drawn about
stage 2's places, have almost none (experiments/transfer_gap/README.md), and
`scatter_obstacles` (ours, with random fields): the field's obstacles are drawn one by one about places
uniform over the disc the UAVs cross (SCATTER_REACH of the goals' mean distance from their centre),
each redrawn while within LAYOUT_CLEARANCE of a start or goal, instead of about stage 2's rings, as
scene 3 spreads its obstacles beside long paths (experiments/train/cacda-crl-scatter/), and
`goal_starts` = P (ours): every reset also moves each UAV's start, with probability P, to a place
GOAL_START_DIST from its own goal at a uniform bearing, with a uniform heading (kept LAYOUT_CLEARANCE
from every obstacle and GOAL_START_SPACING from every other start and goal, else left), so that
episodes also begin where the shipped actors fail: a goal a few metres away, off the heading, among
others (they circle such goals: experiments/transfer_gap/goal_capture_shipped.md). A draw (turn,
shift and field together) that puts a start or goal within LAYOUT_CLEARANCE of an obstacle is drawn
again (the goal obstacles up to GOAL_OBSTACLE_DRAWS times first). `uavs` = (lo, hi) (ours): every
reset keeps a uniformly drawn subset of lo..hi of the scene's UAVs and parks the others (ABSENT) out
of everyone's sight for the episode, so a crossing is also flown sparse: stage 1's 12-UAV crossing
scaled to scene 1's 6 m is ~2x as crowded as scene 1's six UAVs, and every actor loses it
(experiments/curriculum/crossing_scales.md).
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit, prange

from cacda_bench.errors import UserInputError
from cacda_bench.model.geometry import FootprintSet, _point_polygon_distance
from cacda_bench.model.scene import SceneSpec, load_scene
from cacda_bench.sensors.lidar import policy_beam_angles
from cacda_bench.task.layout import Layout
from cacda_bench.task.observation import (
    LIDAR_FRAMES,
    LIDAR_RANGE,
    check_comm_range,
    check_goal_floor,
    floor_goal,
    saturate_neighbor,
)
from cacda_bench.task.reward import (
    RewardConfig,
    angular_term_c,
    check_clearance,
    check_proximity,
    collision_term_c,
    goal_term_c,
)
from cacda_bench.train.obstacles import MAX_VERTS, EnvObstacles, Movers, bounds, centres

UAV_HALF_SIZE = 0.235  # m, iris hull (assets/iris: collision box 0.47 x 0.47)
ACTIVE, ARRIVED, COLLIDED = 0, 1, 2
ABSENT = 3  # left out of the episode (Sim2DConfig.uavs): parked out of sight, never acts or counts
MOTIONS = ("unicycle", "world_lag")  # Sim2DConfig.motion
VISIBILITIES = ("full", "ring")  # Sim2DConfig.visibility
G = 9.80665
LAYOUT_CLEARANCE = 1.0  # m: a turned or shifted start or goal keeps this far from every obstacle
LAYOUT_DRAWS = 1000  # draws before a layout is declared impossible
MAX_MOVERS = 8  # random moving obstacles per environment
MAX_GOAL_OBSTACLES = 6  # random obstacles near the goals per environment
GOAL_OBSTACLE_DIST = (2.0, 6.0)  # m, a goal obstacle's centre from the goal it stands before
GOAL_START_DIST = (1.0, 5.0)  # m, a goal start's distance from its goal (goal_starts)
GOAL_START_SPACING = 2.0  # m, a goal start's least distance from every other start and goal
GOAL_START_DRAWS = 20  # draws of a goal start before the UAV keeps its own
GOAL_OBSTACLE_SPREAD = math.radians(45.0)  # about the way from that goal back to its start
GOAL_OBSTACLE_DRAWS = 20  # per layout, before the layout itself is drawn again
SCATTER_REACH = 1.0  # of the goals' mean distance from their centre: the disc scattered obstacles fill
SCATTER_DRAWS = 50  # per scattered obstacle and layout, before the layout itself is drawn again
PARK = 1.0e4  # m: where a collided UAV waits, out of everyone's sight, until its environment resets
RESPAWN_CLEAR = 2.0  # m: a finished UAV flies again (respawn) once its start is this far from every flyer
# package data (a wheel carries them), written by experiments/transfer_lag/measure.py and visibility.py
_LAG_FILE = Path(__file__).resolve().parent / "measured" / "lag.json"
_RING_FILE = _LAG_FILE.with_name("visibility.json")


def _measured(path: Path) -> dict[str, Any]:
    try:
        return dict(json.loads(path.read_text()))
    except (OSError, ValueError) as exc:
        raise UserInputError(f"{path}: the bench measurement the trainer's models read is unreadable "
                             f"({exc}); reinstall cacda_bench or regenerate it (experiments/transfer_lag/)"
                             ) from None


def _measured_lags() -> tuple[float, float]:
    """τ_v, τ_w from the bench measurement shipped with the package (train/measured/lag.json)."""
    d = _measured(_LAG_FILE)
    return float(d["forward_speed"]["tau_63_s"]), float(d["yaw_rate"]["tau_63_s"])


@dataclass(frozen=True)
class RingModel:
    """What decides whether a planar ring sees another UAV (train/measured/visibility.json;
    the defaults are the values it gave for the iris)."""

    ring_height: float = 0.03  # m, LiDAR mount above the UAV's centre
    hull_half_height: float = 0.055  # m
    phi1: float = 1.5625  # AR(2) of the altitude error at the policy period
    phi2: float = -0.6109
    innovation_std: float = 0.00448  # m
    alpha: float = 0.993  # tilt slope per unit acceleration / g
    beta: float = 0.347  # tilt slope per unit velocity / g (drag)
    tilt_noise: float = 0.00445  # rad, residual of the fit, per axis

    @staticmethod
    def measured() -> RingModel:
        """The model of the bench measurement shipped with the package (train/measured/visibility.json)."""
        d = _measured(_RING_FILE)
        return RingModel(d["ring_height_above_centre_m"], d["hull_half_height_m"],
                         d["altitude"]["ar2"]["phi1"], d["altitude"]["ar2"]["phi2"],
                         d["altitude"]["ar2"]["innovation_std_m"], d["tilt"]["alpha_accel"],
                         d["tilt"]["beta_velocity"], d["tilt"]["residual_std"])

    def stationary(self) -> tuple[float, float]:
        """The AR(2)'s stationary std and lag-1 autocorrelation."""
        r1 = self.phi1 / (1.0 - self.phi2)
        var = self.innovation_std ** 2 / (1.0 - self.phi1 * r1 - self.phi2 * (self.phi1 * r1 + self.phi2))
        return math.sqrt(var), r1


@dataclass(frozen=True)
class Sim2DConfig:
    scene: str = "stage2"
    n_envs: int = 8
    dt: float = 0.1  # s, policy period
    max_steps: int = 1000
    tau_v: float = field(default_factory=lambda: _measured_lags()[0])  # s
    tau_w: float = field(default_factory=lambda: _measured_lags()[1])  # s
    lidar: bool = True  # stage 1 of CRL runs without (the partial network sees none)
    # False: an eq. 9 collision is penalized (R_c every step inside) but the UAV flies on, as on the
    # bench; True (Long et al.): the collision ends the UAV's episode
    collision_terminal: bool = True
    comm: bool = True  # PPO-NC has none: the neighbour observation reads (0, 0)
    # ours: a nearest neighbour farther than this (m) is observed at this range in its own direction
    # (task.observation.saturate_neighbor; None: at any distance, as the paper)
    comm_range: float | None = None
    # ours: a goal nearer than this (m) is observed at this distance in its own direction
    # (task.observation.floor_goal; 0: as it is, as the paper)
    goal_floor: float = 0.0
    # "unicycle" (Long et al.'s Stage robot): speed and yaw rate lag their commands, the UAV moves
    # along its heading. "world_lag": a multicopter under PX4's velocity loop: [vx, 0] is a body-frame
    # setpoint rotated into the world by the yaw, and the world-frame velocity lags it with tau_v, so
    # the course lags the heading in turns (experiments/transfer_lag/turn.md: 5x closer to the bench)
    motion: str = "unicycle"
    # "full": other UAVs are tall squares, always seen; "ring": seen only where the tilted ring plane
    # cuts their hull at their (noisy) altitude (module docstring)
    visibility: str = "full"
    ring: RingModel = field(default_factory=RingModel.measured)
    seed: int = 0  # of the altitude and tilt noise (visibility="ring") and of the scale draws
    # (lo, hi): each environment reset scales the starts and goals by U(lo, hi) (module docstring)
    scale: tuple[float, float] = (1.0, 1.0)
    # ours: each environment reset turns the starts, goals and start headings about the origin by
    # U(0, 2 pi), the obstacles staying put, so the UAVs meet the obstacle field from a new direction in
    # every episode (the paper trains in Table 3's one fixed layout, which a policy can learn by heart)
    rotate: bool = False
    # ours: each environment reset also moves the starts and goals by a vector uniform in the disc of
    # this radius (m), redrawn with the turn while a start or goal is within LAYOUT_CLEARANCE of an obstacle
    shift: float = 0.0
    # ours: each environment reset leaves every obstacle out or gives it a new random shape and a
    # jittered place (train/obstacles.py), so no field, and no shape, is learned by heart
    random_obstacles: bool = False
    # ours: each environment reset draws this many moving discs that cross the UAVs' field (besides the
    # scene's own dynamic obstacles, which every environment flies)
    moving_obstacles: int = 0
    # ours: each environment reset also puts this many random obstacles (random_obstacles' shapes) near
    # the goals: each 2-6 m from a random UAV's goal, within 45 deg of the way back to its start, as
    # scenes 2-3 have obstacles 1.7-5 m from goals where the random fields have almost none
    goal_obstacles: int = 0
    # ours, with random fields: the field's obstacles are drawn at places uniform over the disc the UAVs
    # cross (SCATTER_REACH of the goals' mean distance from their centre, after the turn and shift)
    # instead of about the scene's places, so that obstacles stand anywhere along the paths, beside them
    # and near starts and goals, as scene 3's spread field has them, not only in the central rings
    scatter_obstacles: bool = False
    # ours: each environment reset moves each UAV's start, with this probability, to GOAL_START_DIST from
    # its goal at a random bearing and heading, so that episodes also begin near a goal off the heading
    goal_starts: float = 0.0
    # ours: each environment reset keeps LO..HI of the scene's UAVs (the count uniform, then a uniformly
    # drawn subset); the others are ABSENT for the episode. None: every UAV flies, as the paper
    uavs: tuple[int, int] | None = None
    # dense fields (learner version 2, `respawn`): a UAV that arrived or collided is parked out of sight
    # and flies again from its episode's start, with its goal, once that start is RESPAWN_CLEAR from
    # every flying UAV (Long et al.'s training restarts each robot on its own); False: it waits until
    # its whole environment resets (version 1). Evaluations fly one episode per UAV: False.
    respawn: bool = False
    reward: RewardConfig = field(default_factory=RewardConfig)

    @property
    def layout(self) -> Layout:
        return Layout(self.rotate, self.shift, self.random_obstacles, self.moving_obstacles,
                      self.goal_obstacles, self.scatter_obstacles, self.goal_starts)




def check_moving(n: int, name: str) -> None:
    """Sim2DConfig.moving_obstacles' domain; `name` as the caller's user wrote it."""
    if not (isinstance(n, int) and 0 <= n <= MAX_MOVERS):
        raise UserInputError(f"{name} {n}: expected a whole number of moving obstacles, 0 to {MAX_MOVERS}")


def check_goal_obstacles(n: int, random_obstacles: bool, name: str) -> None:
    """Sim2DConfig.goal_obstacles' domain; `name` as the caller's user wrote it."""
    if not (isinstance(n, int) and 0 <= n <= MAX_GOAL_OBSTACLES):
        raise UserInputError(f"{name} {n}: expected a whole number of goal obstacles, "
                             f"0 to {MAX_GOAL_OBSTACLES}")
    if n and not random_obstacles:
        raise UserInputError(f"{name} {n}: only with random obstacle fields (--random-obstacles), whose "
                             "shapes the goal obstacles take")


def check_scatter(scatter: bool, random_obstacles: bool, name: str) -> None:
    """Sim2DConfig.scatter_obstacles' domain; `name` as the caller's user wrote it."""
    if scatter and not random_obstacles:
        raise UserInputError(f"{name}: only with random obstacle fields (--random-obstacles), whose shapes "
                             "the scattered obstacles take")


def check_goal_starts(p: float, name: str) -> None:
    """Sim2DConfig.goal_starts' domain; `name` as the caller's user wrote it."""
    if not (isinstance(p, (int, float)) and math.isfinite(p) and 0.0 <= p <= 1.0):
        raise UserInputError(f"{name} {p}: expected a share of the UAVs, 0 to 1")


def check_uavs(uavs: tuple[int, int] | None, n: int, name: str) -> None:
    """Sim2DConfig.uavs' domain for a scene of `n` UAVs; `name` as the caller's user wrote it."""
    if uavs is None:
        return
    lo, hi = uavs
    if not (isinstance(lo, int) and isinstance(hi, int) and 2 <= lo <= hi <= n):
        raise UserInputError(f"{name} {lo} {hi}: expected whole numbers 2 <= LO <= HI <= {n} "
                             "(the scene's UAVs)")


def check_shift(shift: float, name: str) -> None:
    """Sim2DConfig.shift's domain; `name` is how the caller's user wrote it (a field, a CLI flag)."""
    if not (math.isfinite(shift) and shift >= 0.0):
        raise UserInputError(f"{name} {shift}: expected a finite radius >= 0 m")


@njit(cache=True)
def _ray_circle(ox: float, oy: float, dx: float, dy: float, cx: float, cy: float, r: float) -> float:
    fx, fy = ox - cx, oy - cy
    b = fx * dx + fy * dy
    c = fx * fx + fy * fy - r * r
    disc = b * b - c
    if disc < 0.0:
        return math.inf
    s = math.sqrt(disc)
    t = -b - s
    if t >= 0.0:
        return t
    t = -b + s  # origin inside: the exit point, as MuJoCo's rays do
    return t if t >= 0.0 else math.inf


@njit(cache=True)
def _ray_segment(ox: float, oy: float, dx: float, dy: float, ax: float, ay: float, bx: float,
                 by: float) -> float:
    ex, ey = bx - ax, by - ay
    den = dx * ey - dy * ex
    if abs(den) < 1e-15:
        return math.inf
    wx, wy = ax - ox, ay - oy
    t = (wx * ey - wy * ex) / den
    u = (wx * dy - wy * dx) / den
    if t >= 0.0 and 0.0 <= u <= 1.0:
        return t
    return math.inf


@njit(cache=True)
def cast(ox: float, oy: float, yaw: float, angles: np.ndarray, max_range: float,
         kind: np.ndarray, circ: np.ndarray, verts: np.ndarray, start: np.ndarray,
         bound: np.ndarray, squares: np.ndarray, skip: int, out: np.ndarray,
         zs: np.ndarray | None = None, z0: float = 0.0, sx: float = 0.0, sy: float = 0.0,
         half_h: float = math.inf) -> None:
    """Distances along `angles` (rad, body frame) from (ox, oy) with heading yaw; max_range on a
    miss. Static footprints (FootprintSet arrays, bounding circles `bound` (F, 3)) and squares
    (K, 4, 2) of the other UAVs (index `skip` is the caster itself). Range culling first.
    With `zs` (K,) the other UAVs' altitudes, a square's hit at range t counts only where the ring's
    height, z0 - t (sx, sy)·u, is within half_h of its UAV's altitude (u the beam's direction)."""
    nf = kind.shape[0]
    cand = np.empty(nf, dtype=np.int64)
    nc = 0
    for k in range(nf):
        if math.hypot(bound[k, 0] - ox, bound[k, 1] - oy) - bound[k, 2] < max_range:
            cand[nc] = k
            nc += 1
    sq = np.empty(squares.shape[0], dtype=np.int64)
    ns = 0
    reach = max_range + UAV_HALF_SIZE * math.sqrt(2.0)
    for j in range(squares.shape[0]):
        if j != skip:
            cx = 0.25 * (squares[j, 0, 0] + squares[j, 1, 0] + squares[j, 2, 0] + squares[j, 3, 0])
            cy = 0.25 * (squares[j, 0, 1] + squares[j, 1, 1] + squares[j, 2, 1] + squares[j, 3, 1])
            if math.hypot(cx - ox, cy - oy) < reach:
                sq[ns] = j
                ns += 1
    for b in range(angles.shape[0]):
        a = yaw + angles[b]
        dx, dy = math.cos(a), math.sin(a)
        best = max_range
        for q in range(nc):
            k = cand[q]
            if kind[k] == 0:
                t = _ray_circle(ox, oy, dx, dy, circ[k, 0], circ[k, 1], circ[k, 2])
            else:
                t = math.inf
                n = start[k + 1] - start[k]
                for e in range(n):
                    i0 = start[k] + e
                    i1 = start[k] + (e + 1) % n
                    t = min(t, _ray_segment(ox, oy, dx, dy, verts[i0, 0], verts[i0, 1],
                                            verts[i1, 0], verts[i1, 1]))
            best = min(best, t)
        slope = sx * dx + sy * dy
        for q in range(ns):
            j = sq[q]
            t = math.inf
            for e in range(4):
                e1 = (e + 1) % 4
                t = min(t, _ray_segment(ox, oy, dx, dy, squares[j, e, 0], squares[j, e, 1],
                                        squares[j, e1, 0], squares[j, e1, 1]))
            if t < best and (zs is None or abs(z0 - t * slope - zs[j]) <= half_h):
                best = t
        out[b] = best


@njit(cache=True)
def _squares(pos: np.ndarray, yaw: np.ndarray, out: np.ndarray) -> None:
    h = UAV_HALF_SIZE
    for j in range(pos.shape[0]):
        c, s = math.cos(yaw[j]), math.sin(yaw[j])
        for e, (lx, ly) in enumerate(((-h, -h), (h, -h), (h, h), (-h, h))):
            out[j, e, 0] = pos[j, 0] + c * lx - s * ly
            out[j, e, 1] = pos[j, 1] + s * lx + c * ly


@njit(cache=True, parallel=True)
def _step(pos: np.ndarray, yaw: np.ndarray, vel: np.ndarray, status: np.ndarray,
          actions: np.ndarray, goals: np.ndarray, prev_dist: np.ndarray, prev_dn: np.ndarray,
          prev_do: np.ndarray, lidar: np.ndarray, do_lidar: bool, angles: np.ndarray, max_range: float,
          kind: np.ndarray, circ: np.ndarray, verts: np.ndarray, start: np.ndarray,
          bound: np.ndarray, dt: float, a_v: float, a_w: float, rew_cfg: np.ndarray,
          terms: np.ndarray, collision_terminal: bool, world_lag: bool, vxy: np.ndarray,
          ring: bool, alt: np.ndarray, slope: np.ndarray, ring_cfg: np.ndarray) -> None:
    """One policy step of every environment (in parallel over environments). vel holds what the
    observation reports, [forward speed, yaw rate]; vxy the world-frame velocity. With `ring`,
    scans see other UAVs through the tilted ring plane: altitudes alt (E, N), slope (E, N, 2) the
    tilt's white residual on entry and the ring's whole slope on return, ring_cfg [ring height,
    hull half height (inf: full visibility), alpha / g, beta / g]. The obstacles are per environment
    (obstacles.EnvObstacles' arrays: kind (E, F), circ (E, F, 3), verts (E, V, 2), start (E, F + 1),
    bound (E, F, 3))."""
    E, N = status.shape
    R_d, d_g, k_g, R_c, R_s, k_w, w_m, d_e = (rew_cfg[0], rew_cfg[1], rew_cfg[2], rew_cfg[3],
                                               rew_cfg[4], rew_cfg[5], rew_cfg[6], rew_cfg[7])
    d_c, k_p, d_p = rew_cfg[8], rew_cfg[9], rew_cfg[10]
    for e in prange(E):
        for i in range(N):
            terms[e, i, :] = 0.0
            if status[e, i] != ACTIVE:
                continue
            v_cmd, w_cmd = actions[e, i, 0], actions[e, i, 1]
            vx0, vy0 = vxy[e, i, 0], vxy[e, i, 1]
            vel[e, i, 1] += a_w * (w_cmd - vel[e, i, 1])
            c, s = math.cos(yaw[e, i]), math.sin(yaw[e, i])
            if world_lag:
                vxy[e, i, 0] += a_v * (v_cmd * c - vxy[e, i, 0])
                vxy[e, i, 1] += a_v * (v_cmd * s - vxy[e, i, 1])
            else:
                vel[e, i, 0] += a_v * (v_cmd - vel[e, i, 0])
                vxy[e, i, 0] = vel[e, i, 0] * c
                vxy[e, i, 1] = vel[e, i, 0] * s
            pos[e, i, 0] += vxy[e, i, 0] * dt
            pos[e, i, 1] += vxy[e, i, 1] * dt
            y = yaw[e, i] + vel[e, i, 1] * dt
            yaw[e, i] = math.atan2(math.sin(y), math.cos(y))
            if world_lag:  # the bench's observation: the world velocity along the new heading
                vel[e, i, 0] = math.cos(yaw[e, i]) * vxy[e, i, 0] + math.sin(yaw[e, i]) * vxy[e, i, 1]
            if ring:  # the ring's slope: tilted by the acceleration and the drag (visibility.json)
                ax, ay = (vxy[e, i, 0] - vx0) / dt, (vxy[e, i, 1] - vy0) / dt
                slope[e, i, 0] += ring_cfg[2] * ax + ring_cfg[3] * vxy[e, i, 0]
                slope[e, i, 1] += ring_cfg[2] * ay + ring_cfg[3] * vxy[e, i, 1]
        obst = np.empty(N)
        for i in range(N):
            best = math.inf
            for k in range(kind.shape[1]):
                if kind[e, k] == 0:
                    d = max(0.0, math.hypot(pos[e, i, 0] - circ[e, k, 0], pos[e, i, 1] - circ[e, k, 1])
                            - circ[e, k, 2])
                else:
                    d = _point_polygon_distance(pos[e, i, 0], pos[e, i, 1], verts[e], start[e, k],
                                                start[e, k + 1], 0.0, 0.0)
                best = min(best, d)
            obst[i] = best
        for i in range(N):
            if status[e, i] != ACTIVE:
                continue
            dn = math.inf
            for j in range(N):
                if j != i:
                    dn = min(dn, math.hypot(pos[e, i, 0] - pos[e, j, 0], pos[e, i, 1] - pos[e, j, 1]))
            dist = math.hypot(pos[e, i, 0] - goals[e, i, 0], pos[e, i, 1] - goals[e, i, 1])
            terms[e, i, 0] = goal_term_c(prev_dist[e, i], dist, R_d, d_g, k_g)
            terms[e, i, 1] = collision_term_c(prev_dn[e, i], dn, obst[i], R_c, R_s, d_e, prev_do[e, i], d_c,
                                              k_p, d_p)
            terms[e, i, 2] = angular_term_c(actions[e, i, 1], k_w, w_m)
            prev_dist[e, i] = dist
            prev_dn[e, i] = dn
            prev_do[e, i] = obst[i]
            if dn <= 2.0 * R_s or obst[i] <= R_s:
                if collision_terminal:
                    status[e, i] = COLLIDED
            elif dist < d_g:
                status[e, i] = ARRIVED
        for i in range(N):  # after every check, so both parties of a collision see it
            if status[e, i] == COLLIDED and pos[e, i, 0] < PARK:
                pos[e, i, 0] = PARK + 3.0 * i
                pos[e, i, 1] = PARK
        if do_lidar:
            sq = np.empty((N, 4, 2))
            _squares(pos[e], yaw[e], sq)
            for i in range(N):
                for f in range(lidar.shape[2] - 1):
                    lidar[e, i, f, :] = lidar[e, i, f + 1, :]
                buf = np.empty(angles.shape[0])
                cast(pos[e, i, 0], pos[e, i, 1], yaw[e, i], angles, max_range, kind[e], circ[e], verts[e],
                     start[e], bound[e], sq, i, buf, alt[e], alt[e, i] + ring_cfg[0], slope[e, i, 0],
                     slope[e, i, 1], ring_cfg[1])
                for b in range(angles.shape[0]):
                    lidar[e, i, lidar.shape[2] - 1, b] = buf[b]


class Sim2D:
    """`n_envs` copies of a scene's UAVs. Arrays are (E, N, ...) and public for the trainer."""

    def __init__(self, config: Sim2DConfig | None = None, scene: SceneSpec | None = None):
        self.config = cfg = config or Sim2DConfig()
        if cfg.motion not in MOTIONS:
            raise UserInputError(f"motion model {cfg.motion!r}: choose one of {', '.join(MOTIONS)}")
        if cfg.visibility not in VISIBILITIES:
            raise UserInputError(f"visibility model {cfg.visibility!r}: choose one of "
                                 f"{', '.join(VISIBILITIES)}")
        self.scene = scene or load_scene(cfg.scene)
        check_moving(cfg.moving_obstacles, "moving obstacles")
        check_goal_obstacles(cfg.goal_obstacles, cfg.random_obstacles, "goal obstacles")
        check_scatter(cfg.scatter_obstacles, cfg.random_obstacles, "scattered obstacles")
        check_goal_starts(cfg.goal_starts, "goal starts")
        check_comm_range(cfg.comm_range, "communication range")
        check_goal_floor(cfg.goal_floor, "goal floor")
        lo, hi = cfg.scale
        if not 0.0 < lo <= hi:
            raise UserInputError(f"scale {lo} {hi}: expected 0 < LO <= HI")
        self.scaled = (lo, hi) != (1.0, 1.0)
        if self.scaled and self.scene.obstacles:
            raise UserInputError(f"scale {lo} {hi}: {self.scene.id} has obstacles; the scene is scaled "
                                 "only without them")
        check_shift(cfg.shift, "shift")
        if cfg.random_obstacles and not self.scene.obstacles:
            raise UserInputError(f"random obstacles: {self.scene.id} has no obstacles to redraw")
        self.E, self.N = cfg.n_envs, self.scene.n_uavs
        check_uavs(cfg.uavs, self.N, f"{self.scene.id}: uavs")
        # the subsets' range, where some UAVs may sit an episode out
        self.subset = cfg.uavs if cfg.uavs is not None and cfg.uavs[0] < self.N else None
        self.footprints = fs = FootprintSet([o.shape for o in self.scene.obstacles])
        self.kind, self.circ, self.verts, self.start = fs.kind, fs.circ, fs.verts, fs.start
        # what the kernels fly: each environment's own footprints (a copy of the scene's when fixed);
        # the scene's own stay in kind/circ/verts/start/bound
        K = cfg.goal_obstacles  # slots fs.size.. (absent discs until drawn), between the field and movers
        slots = MAX_VERTS * (fs.size + K) if cfg.random_obstacles else 0
        try:
            self.movers = Movers.of_scene(self.scene.dynamic_obstacles, cfg.moving_obstacles, cfg.n_envs,
                                          first=fs.size + K)
        except ValueError as exc:
            raise UserInputError(f"{self.scene.id}: {exc}") from None
        self.obstacles = EnvObstacles.fixed(fs, cfg.n_envs, slots, movers=K + self.movers.size)
        self.obstacle_centres = centres(fs)
        self.bound = bounds(fs)
        if self.verts.shape[0] == 0:
            self.verts = np.zeros((1, 2))
        self.angles = policy_beam_angles()
        self.goals = np.array([u.goal for u in self.scene.uavs])
        self.starts = np.array([u.start for u in self.scene.uavs])
        self.start_yaw = np.array([u.yaw for u in self.scene.uavs])
        r = cfg.reward
        check_clearance(r.d_c, r.R_s, "clearance")
        check_proximity(r.k_p, r.d_p, r.R_s, "proximity")
        self.rew_cfg = np.array([r.R_d, r.d_g, r.k_g, r.R_c, r.R_s, r.k_w, r.w_m, r.d_e, r.d_c, r.k_p, r.d_p])
        self.a_v = 1.0 - math.exp(-cfg.dt / cfg.tau_v)
        self.a_w = 1.0 - math.exp(-cfg.dt / cfg.tau_w)
        rm = cfg.ring
        # full visibility: an unbounded hull, so every crossed square is seen (the altitudes stay 0)
        half_h = rm.hull_half_height if cfg.visibility == "ring" else math.inf
        self.ring_cfg = np.array([rm.ring_height, half_h, rm.alpha / G, rm.beta / G])
        self.rng = np.random.default_rng(cfg.seed)
        self.scale_rng = np.random.default_rng([cfg.seed, 1])  # its own stream: scale (1, 1) draws none
        self.rotate_rng = np.random.default_rng([cfg.seed, 2])  # likewise: rotate=False draws none
        self.shift_rng = np.random.default_rng([cfg.seed, 3])  # likewise: shift=0 draws none
        self.obstacle_rng = np.random.default_rng([cfg.seed, 4])  # likewise: a fixed field draws none
        self.mover_rng = np.random.default_rng([cfg.seed, 5])  # likewise: no random movers, no draws
        self.uav_rng = np.random.default_rng([cfg.seed, 6])  # likewise: every UAV flying draws none
        self.goal_obstacle_rng = np.random.default_rng([cfg.seed, 7])  # likewise: none asked, none drawn
        self.goal_start_rng = np.random.default_rng([cfg.seed, 8])  # likewise: goal_starts 0 draws none
        E, N = self.E, self.N
        self.env_goals = np.broadcast_to(self.goals, (E, N, 2)).copy()  # this episode's goals per env
        self.env_starts = np.broadcast_to(self.starts, (E, N, 2)).copy()  # and starts (respawn)
        self.env_start_yaw = np.broadcast_to(self.start_yaw, (E, N)).copy()
        self.alt = np.zeros((E, N))  # altitude error now and one policy step before (visibility="ring")
        self.alt_prev = np.zeros((E, N))
        self.slope = np.zeros((E, N, 2))  # each ring's tilt as the slope of its plane
        self.pos = np.zeros((E, N, 2))
        self.yaw = np.zeros((E, N))
        self.vel = np.zeros((E, N, 2))
        self.vxy = np.zeros((E, N, 2))
        self.status = np.zeros((E, N), dtype=np.int64)
        self.prev_dist = np.zeros((E, N))
        self.prev_dn = np.zeros((E, N))
        self.prev_do = np.full((E, N), np.inf)  # the nearest obstacle's distance one step before
        self.t = np.zeros(E, dtype=np.int64)
        self.lidar = np.full((E, N, LIDAR_FRAMES, len(self.angles)), LIDAR_RANGE)
        self.terms = np.zeros((E, N, 3))
        self.episodes = 0  # finished UAV episodes (arrived, collided or truncated)
        self.collision_steps = 0  # agent-steps that drew R_c
        for e in range(E):
            self.reset_env(e)

    def reset_env(self, e: int) -> None:
        if self.scaled:
            k = self.scale_rng.uniform(*self.config.scale)
            starts, self.env_goals[e] = k * self.starts, k * self.goals
        else:
            starts, self.env_goals[e] = self.starts, self.goals
        yaw = self.start_yaw
        if self.config.layout.redrawn:
            starts, self.env_goals[e], th = self._moved_layout(e, starts, self.env_goals[e])
            yaw = self.start_yaw + th
        if self.config.goal_starts > 0.0:
            starts, yaw = self._goal_starts(e, starts, self.env_goals[e], yaw)
        self.pos[e] = starts
        self.yaw[e] = yaw
        self.env_starts[e] = starts
        self.env_start_yaw[e] = yaw
        self.vel[e] = 0.0
        self.vxy[e] = 0.0
        self.status[e] = ACTIVE
        if self.subset is not None:
            lo, hi = self.subset
            out = self.uav_rng.permutation(self.N)[int(self.uav_rng.integers(lo, hi + 1)):]
            self.status[e, out] = ABSENT
            self.pos[e, out, 0] = PARK + 3.0 * out  # where a collided UAV waits
            self.pos[e, out, 1] = PARK
        self.t[e] = 0
        if self.movers.size:  # the random movers drawn anew (the scene's stay), all placed at t = 0
            self.movers.draw(e, starts, self.mover_rng, LAYOUT_CLEARANCE)
            self.movers.place(self.obstacles, self.t * self.config.dt)
        self.prev_dist[e] = np.hypot(*(starts - self.env_goals[e]).T)
        self.prev_dn[e] = self._nearest(e)  # from the starts, the absent UAVs parked
        self.prev_do[e] = np.inf  # the clearance shaping starts at the first step's distance
        ring = self.config.visibility == "ring"
        if ring:  # hovering at the start: level rings, altitudes from the AR(2)'s stationary law
            std, r1 = self.config.ring.stationary()
            self.alt[e] = self.rng.normal(0.0, std, self.N)
            self.alt_prev[e] = r1 * self.alt[e] + self.rng.normal(0.0, std * math.sqrt(1 - r1 * r1), self.N)
            self.slope[e] = 0.0
        if self.config.lidar:
            self._first_scans(e, range(self.N))

    def _first_scans(self, e: int, uavs: Iterable[int]) -> None:
        """The scan of each of `uavs` in environment e, level, repeated over its stack (Long et al.)."""
        sq = np.empty((self.N, 4, 2))
        _squares(self.pos[e], self.yaw[e], sq)
        buf = np.empty(len(self.angles))
        ob = self.obstacles
        for i in uavs:
            cast(self.pos[e, i, 0], self.pos[e, i, 1], self.yaw[e, i], self.angles, LIDAR_RANGE,
                 ob.kind[e], ob.circ[e], ob.verts[e], ob.start[e], ob.bound[e], sq, i, buf, self.alt[e],
                 self.alt[e, i] + self.ring_cfg[0], 0.0, 0.0, self.ring_cfg[1])
            self.lidar[e, i] = buf

    def _nearest(self, e: int) -> np.ndarray:
        """(N,) each UAV's distance to the nearest other UAV of environment e (parked ones far off)."""
        p = self.pos[e]
        d = np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])
        np.fill_diagonal(d, np.inf)
        return d.min(axis=1)

    def respawn(self) -> np.ndarray:
        """Dense fields (`respawn`): every UAV that arrived or collided is parked out of sight, and flies
        again from its episode's start with its goal, at rest, once that start is RESPAWN_CLEAR from
        every flying UAV (in UAV order, each respawned one counting for the next). The flyers' last
        neighbour distance is then taken anew, so eq. 9's approach term sees their own motion only.
        Environments at the step cap are left to their reset. Returns (E, N) who flew again."""
        out = np.zeros((self.E, self.N), dtype=bool)
        if not self.config.respawn:
            return out
        waiting = (self.status == ARRIVED) | (self.status == COLLIDED)
        waiting[self.truncated()] = False
        for e in map(int, np.flatnonzero(waiting.any(axis=1))):
            for i in np.flatnonzero(waiting[e]):
                if self.pos[e, i, 0] < PARK:  # an arrival waits out of sight, as a collision does
                    self.pos[e, i] = (PARK + 3.0 * i, PARK)
                fly = self.status[e] == ACTIVE
                s = self.env_starts[e, i]
                if fly.any() and np.hypot(*(self.pos[e, fly] - s).T).min() < RESPAWN_CLEAR:
                    continue
                self.pos[e, i] = s
                self.yaw[e, i] = self.env_start_yaw[e, i]
                self.vel[e, i] = 0.0
                self.vxy[e, i] = 0.0
                self.slope[e, i] = 0.0
                self.status[e, i] = ACTIVE
                self.prev_dist[e, i] = float(np.hypot(*(s - self.env_goals[e, i])))
                self.prev_do[e, i] = np.inf
                out[e, i] = True
            if out[e].any():
                if self.config.lidar:
                    self._first_scans(e, np.flatnonzero(out[e]))
                fly = self.status[e] == ACTIVE
                self.prev_dn[e, fly] = self._nearest(e)[fly]
        return out

    def _moved_layout(self, e: int, starts: np.ndarray,
                      goals: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """The starts and goals turned (`rotate`) and shifted (`shift`), and environment e's obstacle
        field redrawn (`random_obstacles`), by one draw that keeps every start and goal
        LAYOUT_CLEARANCE from every obstacle; and the angle turned."""
        cfg = self.config
        for _ in range(LAYOUT_DRAWS):
            if cfg.random_obstacles and not cfg.scatter_obstacles:
                self.obstacles.draw(e, self.obstacle_centres, self.obstacle_rng)
            th = self.rotate_rng.uniform(0.0, 2.0 * math.pi) if cfg.rotate else 0.0
            d = np.zeros(2)
            if cfg.shift > 0.0:  # uniform in the disc
                r = cfg.shift * math.sqrt(self.shift_rng.uniform())
                phi = self.shift_rng.uniform(0.0, 2 * math.pi)
                d = r * np.array([math.cos(phi), math.sin(phi)])
            rot = np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])
            s, g = starts @ rot.T + d, goals @ rot.T + d
            ends = np.vstack([s, g])
            n_field = self.footprints.size
            # a scattered field keeps the clearance obstacle by obstacle as it is drawn
            clear = (self._scatter(e, g, ends) if cfg.scatter_obstacles
                     else self.obstacles.distances(e, ends, n_field).min() >= LAYOUT_CLEARANCE)
            if not clear:
                continue
            if not cfg.goal_obstacles:
                return s, g, th
            for _ in range(GOAL_OBSTACLE_DRAWS):
                self.obstacles.draw(e, self._goal_obstacle_centres(s, g), self.goal_obstacle_rng,
                                    first=n_field, drop=False)
                if self.obstacles.distances(e, ends, self.movers.first).min() >= LAYOUT_CLEARANCE:
                    return s, g, th
        raise UserInputError(f"{self.scene.id}: no turn/shift (shift {cfg.shift} m) or obstacle field in "
                             f"{LAYOUT_DRAWS} draws keeps every start and goal {LAYOUT_CLEARANCE} m from "
                             "the obstacles")

    def _goal_starts(self, e: int, starts: np.ndarray, goals: np.ndarray,
                     yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The starts and headings with each UAV's start moved, with probability goal_starts, to
        GOAL_START_DIST from its goal at a uniform bearing and a uniform heading; a place within
        LAYOUT_CLEARANCE of an obstacle or GOAL_START_SPACING of another start or goal is drawn again,
        up to GOAL_START_DRAWS times, and then the UAV keeps its start."""
        rng = self.goal_start_rng
        starts, yaw = starts.copy(), np.array(yaw, dtype=float)
        moved = rng.uniform(size=self.N) < self.config.goal_starts
        for i in np.flatnonzero(moved):
            others = np.vstack([np.delete(starts, i, axis=0), np.delete(goals, i, axis=0)])
            for _ in range(GOAL_START_DRAWS):
                r, phi = rng.uniform(*GOAL_START_DIST), rng.uniform(0.0, 2.0 * math.pi)
                at = goals[i] + r * np.array([math.cos(phi), math.sin(phi)])
                if (np.hypot(*(others - at).T).min() >= GOAL_START_SPACING and
                        self.obstacles.distances(e, at[None], self.movers.first).min() >= LAYOUT_CLEARANCE):
                    starts[i], yaw[i] = at, rng.uniform(-math.pi, math.pi)
                    break
        return starts, yaw

    def _scatter(self, e: int, goals: np.ndarray, ends: np.ndarray) -> bool:
        """Environment e's field obstacles drawn one by one (random_obstacles' shapes, each left out by
        DROP_SHARE) about places uniform in the disc of SCATTER_REACH times the goals' mean distance from
        their centre, each redrawn up to SCATTER_DRAWS times while within LAYOUT_CLEARANCE of a start or
        goal (`ends`). False where one stayed too close: the caller draws the layout again."""
        rng = self.obstacle_rng
        centre = goals.mean(axis=0)
        reach = SCATTER_REACH * float(np.mean(np.hypot(*(goals - centre).T)))
        for k in range(self.footprints.size):
            for _ in range(SCATTER_DRAWS):
                rho, phi = reach * math.sqrt(rng.uniform()), rng.uniform(0.0, 2.0 * math.pi)
                at = centre + rho * np.array([math.cos(phi), math.sin(phi)])
                self.obstacles.draw(e, at[None], rng, first=k)
                if self.obstacles.distances(e, ends, k + 1).min() >= LAYOUT_CLEARANCE:
                    break
            else:
                return False
        return True

    def _goal_obstacle_centres(self, starts: np.ndarray, goals: np.ndarray) -> np.ndarray:
        """(goal_obstacles, 2) m: each 2-6 m from a random UAV's goal, within 45 deg of the way back."""
        rng = self.goal_obstacle_rng
        out = np.empty((self.config.goal_obstacles, 2))
        for k in range(out.shape[0]):
            i = int(rng.integers(self.N))
            back = starts[i] - goals[i]
            a = math.atan2(back[1], back[0]) + rng.uniform(-GOAL_OBSTACLE_SPREAD, GOAL_OBSTACLE_SPREAD)
            out[k] = goals[i] + rng.uniform(*GOAL_OBSTACLE_DIST) * np.array([math.cos(a), math.sin(a)])
        return out

    def step(self, actions: np.ndarray) -> np.ndarray:
        """Advance every environment by one policy step with actions (E, N, 2) (clipped to
        eq. 6's box). Returns the status before the step (E, N): who acted."""
        acted = self.status == ACTIVE
        act = np.clip(actions, [0.0, -1.0], [1.0, 1.0])
        ring = self.config.visibility == "ring"
        if ring:
            rm = self.config.ring
            new = rm.phi1 * self.alt + rm.phi2 * self.alt_prev + self.rng.normal(0.0, rm.innovation_std,
                                                                                 self.alt.shape)
            self.alt_prev[...] = self.alt
            self.alt[...] = new
            self.slope[...] = self.rng.normal(0.0, rm.tilt_noise, self.slope.shape)
        if self.movers.size:  # where the moving obstacles are when the UAVs have moved
            self.movers.place(self.obstacles, (self.t + 1) * self.config.dt)
        _step(self.pos, self.yaw, self.vel, self.status, act, self.env_goals, self.prev_dist,
              self.prev_dn, self.prev_do, self.lidar, self.config.lidar, self.angles, LIDAR_RANGE,
              self.obstacles.kind,
              self.obstacles.circ, self.obstacles.verts, self.obstacles.start, self.obstacles.bound,
              self.config.dt, self.a_v, self.a_w,
              self.rew_cfg, self.terms, self.config.collision_terminal,
              self.config.motion == "world_lag", self.vxy, ring, self.alt, self.slope, self.ring_cfg)
        self.collision_steps += int(np.sum(acted & (self.terms[:, :, 1] == self.rew_cfg[3])))
        self.t += 1
        self.episodes += int(np.sum(acted & (self.status != ACTIVE)))
        return acted

    def truncated(self) -> np.ndarray:
        """(E,) environments at the step cap."""
        return self.t >= self.config.max_steps

    def finished(self) -> np.ndarray:
        """(E,) environments where every UAV has finished, or at the step cap."""
        return np.all(self.status != ACTIVE, axis=1) | self.truncated()

    def observation(self) -> dict[str, np.ndarray]:
        """Eq. 5 for every UAV: lidar (E, N, 3, 512), goal/neighbor/velocity (E, N, 2)."""
        c, s = np.cos(self.yaw), np.sin(self.yaw)
        g = self.env_goals - self.pos
        goal = np.stack([c * g[..., 0] + s * g[..., 1], -s * g[..., 0] + c * g[..., 1]], axis=-1)
        rel = self.pos[:, None, :, :] - self.pos[:, :, None, :]  # [e, i, j] = p_j - p_i
        d = np.hypot(rel[..., 0], rel[..., 1])
        idx = np.arange(self.N)
        d[:, idx, idx] = np.inf
        # a parked UAV (collided, or waiting to respawn, or absent) broadcasts nothing; with no other
        # UAV in the field the neighbour reads (0, 0), as the bench's link with no message
        d[np.broadcast_to((self.pos[:, None, :, 0] >= PARK), d.shape)] = np.inf
        if self.N > 1 and self.config.comm:
            j = np.argmin(d, axis=2)
            near = np.take_along_axis(rel, j[..., None, None], axis=2)[:, :, 0, :]
            near[~np.isfinite(np.take_along_axis(d, j[..., None], axis=2)[..., 0])] = 0.0
            neighbor = saturate_neighbor(np.stack([c * near[..., 0] + s * near[..., 1],
                                                   -s * near[..., 0] + c * near[..., 1]], axis=-1),
                                         self.config.comm_range)
        else:
            neighbor = np.zeros_like(goal)
        return {
            "lidar": self.lidar.astype(np.float32),
            "goal": floor_goal(goal.astype(np.float32), self.config.goal_floor),
            "neighbor": neighbor.astype(np.float32),
            "velocity": self.vel.astype(np.float32),
        }

    def state_dict(self) -> dict[str, Any]:
        return {k: getattr(self, k).copy() for k in
                ("pos", "yaw", "vel", "vxy", "status", "prev_dist", "prev_dn", "prev_do", "t", "lidar", "alt",
                 "alt_prev", "slope", "env_goals", "env_starts",
                 "env_start_yaw")} | {"episodes": self.episodes,
                                                       "rng": self.rng.bit_generator.state,
                                                       "scale_rng": self.scale_rng.bit_generator.state,
                                                       "rotate_rng": self.rotate_rng.bit_generator.state,
                                                       "shift_rng": self.shift_rng.bit_generator.state,
                                                       "obstacle_rng": self.obstacle_rng.bit_generator.state,
                                                       "mover_rng": self.mover_rng.bit_generator.state,
                                                       "uav_rng": self.uav_rng.bit_generator.state,
                                                       "goal_obstacle_rng":
                                                           self.goal_obstacle_rng.bit_generator.state,
                                                       "goal_start_rng":
                                                           self.goal_start_rng.bit_generator.state,
                                                       **self.obstacles.state_dict(),
                                                       **self.movers.state_dict()}

    def load_state_dict(self, d: dict) -> None:
        """The state `state_dict` wrote (learner version 2 checkpoints hold every key)."""
        for k in ("pos", "yaw", "vel", "vxy", "status", "prev_dist", "prev_dn", "prev_do", "t", "lidar",
                  "alt", "alt_prev", "slope", "env_goals", "env_starts", "env_start_yaw"):
            getattr(self, k)[...] = d[k]
        self.episodes = int(d["episodes"])
        for k in ("rng", "scale_rng", "rotate_rng", "shift_rng", "obstacle_rng", "mover_rng", "uav_rng",
                  "goal_obstacle_rng", "goal_start_rng"):
            getattr(self, k).bit_generator.state = d[k]
        self.obstacles.load_state_dict(d)
        self.movers.load_state_dict(d)
