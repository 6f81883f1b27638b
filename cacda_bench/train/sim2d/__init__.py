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

from cacda_bench.train.sim2d.config import (
    _RING_FILE,
    ABSENT,
    ACTIVE,
    ARRIVED,
    COLLIDED,
    GOAL_OBSTACLE_DIST,
    GOAL_OBSTACLE_SPREAD,
    GOAL_START_DIST,
    GOAL_START_SPACING,
    LAYOUT_CLEARANCE,
    MOTIONS,
    PARK,
    RESPAWN_CLEAR,
    SCATTER_REACH,
    VISIBILITIES,
    G,
    RingModel,
    Sim2DConfig,
    check_goal_obstacles,
    check_goal_starts,
    check_moving,
    check_scatter,
    check_shift,
    check_uavs,
)
from cacda_bench.train.sim2d.env import Sim2D
from cacda_bench.train.sim2d.lidar import _squares, cast

__all__ = [
    "ABSENT",
    "ACTIVE",
    "ARRIVED",
    "COLLIDED",
    "GOAL_OBSTACLE_DIST",
    "GOAL_OBSTACLE_SPREAD",
    "GOAL_START_DIST",
    "GOAL_START_SPACING",
    "LAYOUT_CLEARANCE",
    "MOTIONS",
    "PARK",
    "RESPAWN_CLEAR",
    "SCATTER_REACH",
    "VISIBILITIES",
    "_RING_FILE",
    "G",
    "RingModel",
    "Sim2D",
    "Sim2DConfig",
    "_squares",
    "cast",
    "check_goal_obstacles",
    "check_goal_starts",
    "check_moving",
    "check_scatter",
    "check_shift",
    "check_uavs",
]
