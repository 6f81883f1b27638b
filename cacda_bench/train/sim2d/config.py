"""The 2-D simulator's settings (Sim2DConfig), its constants, the measured lag and ring models it reads,
and the checks of its options."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from cacda_bench.errors import UserInputError
from cacda_bench.task.layout import Layout
from cacda_bench.task.reward import (
    RewardConfig,
)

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
_LAG_FILE = Path(__file__).resolve().parents[1] / "measured" / "lag.json"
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
