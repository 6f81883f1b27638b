"""A stage's settings, declared once: what a stage trains with besides its scene and network (the 2-D
models, the layout drawn at each reset, the reward's options, the exploration noise, PPO's per-stage
values, what the UAVs observe, CRL's rehearsal of stage 1).

Each field carries its command-line flag, its argparse form and help, its check and its part of a stage's
name. From this one declaration come the trainer's flags (`add_arguments`, `from_args`), the stage
record (`StagePlan` in trainer/curriculum.py is these settings plus the stage's identity, recorded flat),
the simulator's and the reward's configuration of a stage (`sim_config` there), and a resume's rule: a
resume whose settings differ from the last stage's ends that stage where it is and trains the rest of the
budget in a new stage named by the changes (`changes`), in this declaration's order.

Defaults are the paper's (Table 2, its fixed Table 3 layout, its reward); every other value is ours.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from cacda_bench.errors import UserInputError
from cacda_bench.task.layout import Layout
from cacda_bench.task.observation import check_comm_range, check_goal_floor
from cacda_bench.task.reward import RewardConfig, check_clearance, check_proximity
from cacda_bench.train.sim2d import (
    MOTIONS,
    VISIBILITIES,
    check_goal_obstacles,
    check_goal_starts,
    check_moving,
    check_scatter,
    check_shift,
)

SIGMA = 0.3  # the paper's fixed "set sigma" of the exploration noise (ours to choose: it gives none)
NEW_STAGE = ("Resuming a run with a change of it trains the rest of the budget as a new stage")


def check_sigma(sigma: float, name: str) -> None:
    """An exploration noise's domain; `name` as the caller's user wrote it."""
    if not (math.isfinite(sigma) and 0.0 < sigma <= 1.0):
        raise UserInputError(f"{name} {sigma}: expected a standard deviation in (0, 1] "
                             "(the actions are speeds of at most 1 m/s and 1 rad/s)")


def check_lr(lr: float, name: str) -> None:
    """An Adam step size (`name` its flag in the message): finite and positive."""
    if not (math.isfinite(lr) and lr > 0.0):  # also refuses NaN
        raise UserInputError(f"{name} {lr}: expected an Adam step size > 0")


def check_lam(lam: float, name: str) -> None:
    """A GAE lambda (`name` its flag in the message): in [0, 1]."""
    if not (math.isfinite(lam) and 0.0 <= lam <= 1.0):
        raise UserInputError(f"{name} {lam}: expected a GAE lambda in [0, 1]")


@dataclass(frozen=True)
class Setting:
    """A field's command line (flag, argparse keywords, help) and its part of a new stage's name."""

    flag: str
    part: Callable[[Any], str]
    help: str
    argparse: dict[str, Any]


def setting(default: Any, flag: str, part: Callable[[Any], str], help: str, **argparse_kw: Any) -> Any:
    return field(default=default, metadata={"setting": Setting(flag, part, help, argparse_kw)})


def _prox(p: tuple[float, float]) -> tuple[float, float]:
    """A proximity setting as compared and recorded: off is (0, 0) whatever its range."""
    return (0.0, 0.0) if float(p[0]) == 0.0 else (float(p[0]), float(p[1]))


def _pair(v: Any) -> tuple[float, float] | None:
    return None if v is None else (float(v[0]), float(v[1]))


@dataclass(frozen=True)
class StageSettings:
    """What a stage trains with (module docstring); values normalised on construction, so that two equal
    settings compare equal whatever form (int or float, list or tuple) they were given in."""

    motion: str = setting(
        "unicycle", "motion", str,
        "the 2-D motion model (train/sim2d/): unicycle (Long et al.'s, the default) or world_lag (the "
        "world-frame velocity lags the body setpoint, as PX4's loop does)", choices=MOTIONS)
    visibility: str = setting(
        "full", "visibility", str,
        "how the LiDAR sees other UAVs (train/sim2d/): full (tall squares, the default) or ring (only where "
        "the tilted ring plane cuts their hull at their noisy altitude, as on the bench)",
        choices=VISIBILITIES)
    rotate: bool = setting(
        False, "rotate-layout", lambda v: "rotate" if v else "fixed",
        "stage 2: turn the starts, goals and headings about the obstacle field's centre by a random angle at "
        "every reset, so no layout can be learned by heart (ours; default: Table 3's fixed layout, as the "
        "paper)", action="store_true")
    shift: float = setting(
        0.0, "shift-layout", lambda v: f"shift{v:g}",
        "stage 2: also move the starts and goals by a random vector within D m at every reset (redrawn while "
        "a start or goal is within 1 m of an obstacle), so the paths meet the obstacles off the field's "
        "diameters (ours; default 0)", type=float, metavar="D")
    random_obstacles: bool = setting(
        False, "random-obstacles", lambda v: "randobst" if v else "fixedobst",
        "stage 2: at every reset leave each obstacle out (1 in 4) or give it a new random shape (disc or "
        "convex polygon of 3-6 vertices, walls and triangles among them) and a place jittered within 1 m "
        "(ours; default: the scene's fixed field, as the paper)", action="store_true")
    moving_obstacles: int = setting(
        0, "moving-obstacles", lambda v: f"moving{v}",
        "stage 2: at every reset draw K discs (r 0.3-0.7 m, 0.5-1 m/s) that cross the UAVs' field on "
        "straight lines, as scenes 2-3's cylinders do (ours; default 0: Table 3's static field, as the "
        "paper)", type=int, metavar="K")
    goal_obstacles: int = setting(
        0, "goal-obstacles", lambda v: f"goal{v}",
        "stage 2 with --random-obstacles: at every reset also put K random obstacles 2-6 m before random "
        "UAVs' goals, as scenes 2-3 have obstacles 1.7-5 m from goals where the random fields have almost "
        "none (ours; default 0)", type=int, metavar="K")
    goal_starts: float = setting(
        0.0, "goal-starts", lambda v: f"gstart{v:g}",
        "stage 2: at every reset also start each UAV, with probability P, 1-5 m from its goal at a random "
        "bearing and heading (kept 1 m from obstacles, 2 m from other starts and goals), so episodes also "
        "begin near a goal off the heading, which the shipped actors circle (ours; default 0)",
        type=float, metavar="P")
    scatter_obstacles: bool = setting(
        False, "scatter-obstacles", lambda v: "scatter" if v else "placed",
        "stage 2 with --random-obstacles: draw the field's obstacles at places uniform over the disc the "
        "UAVs cross (to the goals' distance from their centre, after the turn and shift) instead of about "
        "the scene's rings, so obstacles stand anywhere along, beside and near the ends of the paths, as in "
        "scene 3's spread field (ours; default: about the scene's places)", action="store_true")
    sigma: float = setting(
        SIGMA, "sigma", lambda v: f"sigma{v:g}",
        "the exploration noise's standard deviation, of both actions (the paper's fixed \"set sigma\"; "
        "default 0.3; ours to change)", type=float)
    clearance: float = setting(
        0.0, "clearance", lambda v: f"clear{v:g}",
        "also shape the reward near obstacles as eq. 9 does near neighbours: ln(d_o/D) * (decrease of d_o) "
        "while the nearest obstacle is within D m (ours; default 0: off, the paper's reward)",
        type=float, metavar="D")
    proximity: tuple[float, float] = setting(
        (0.0, 0.0), "proximity", lambda v: f"prox{v[0]:g}-{v[1]:g}",
        "also penalise every step near obstacles: K at contact, falling linearly to 0 at D m from the "
        "nearest obstacle; not refunded on leaving, so it changes what is optimal (ours; default K 0: off, "
        "the paper's reward)", type=float, nargs=2, metavar=("K", "D"))
    t_max: int = setting(
        8000, "t-max", lambda v: f"tmax{v}", "T_max of Algorithm 1, samples per iteration (Table 2: 8000)",
        type=int)
    lam: float = setting(
        0.95, "gae-lambda", lambda v: f"lam{v:g}",
        "GAE's lambda of the advantages (Table 2: 0.95); smaller trusts the critic more and lowers the "
        "policy gradient's noise (ours to change)", type=float)
    lr_v: float = setting(
        1e-3, "critic-lr", lambda v: f"lrv{v:g}",
        "Adam's step size of the critic's fit, lr_phi (Table 2: 1e-3); smaller fits each batch less closely "
        "(ours to change)", type=float)
    comm_range: float | None = setting(
        None, "comm-range", lambda v: "commall" if v is None else f"comm{v:g}",
        "observe the nearest neighbour at most R m away: a farther one is reported at R m in its own "
        "direction (ours; default: at any distance, as the paper). The policy file records it and the "
        "bench's adapter applies it", type=float, metavar="R")
    goal_floor: float = setting(
        0.0, "goal-floor", lambda v: f"gfloor{v:g}",
        "observe each goal at least F m away: a nearer one is reported at F m in its own direction, so the "
        "actor steers on a near goal's bearing as on a far one's (ours; default 0: as it is, as the paper). "
        "The policy file records it and the bench's adapter applies it", type=float, metavar="F")
    # CRL's stage 2: this many of the run's environments fly stage 1's crossing, with LiDAR, scaled by
    # U(lo, hi) of `rehearsal_scale` (None: as stage 1's scale), keeping `rehearsal_uavs` LO..HI of its 12
    # UAVs at each reset (None: all); compared and named as one setting (Rehearsal)
    rehearsal: int = setting(
        0, "stage2-rehearsal", str,
        "cacda-crl: N of the --envs environments fly stage 1's crossing (scaled as --stage1-scale, with "
        "LiDAR) throughout stage 2, so that stage 2 keeps stage 1's skill (ours; default 0, stage 2 on its "
        "own scene only, as the paper)", type=int, metavar="N")
    rehearsal_scale: tuple[float, float] | None = setting(
        None, "rehearsal-scale", str,
        "cacda-crl with --stage2-rehearsal: scale the rehearsed crossing by U(LO, HI) instead of "
        "--stage1-scale's range", type=float, nargs=2, metavar=("LO", "HI"))
    rehearsal_uavs: tuple[int, int] | None = setting(
        None, "rehearsal-uavs", str,
        "cacda-crl with --stage2-rehearsal: every reset of a rehearsed crossing keeps a random LO..HI of "
        "its 12 UAVs (the others sit the episode out), so the crossing is also flown sparse (ours; default: "
        "all 12)", type=int, nargs=2, metavar=("LO", "HI"))

    def __post_init__(self) -> None:
        norm = {"shift": float(self.shift), "goal_starts": float(self.goal_starts),
                "sigma": float(self.sigma),
                "clearance": float(self.clearance), "proximity": _prox(self.proximity),
                "t_max": int(self.t_max), "lam": float(self.lam), "lr_v": float(self.lr_v),
                "comm_range": None if self.comm_range is None else float(self.comm_range),
                "goal_floor": float(self.goal_floor), "moving_obstacles": int(self.moving_obstacles),
                "goal_obstacles": int(self.goal_obstacles), "rehearsal": int(self.rehearsal),
                "rehearsal_scale": _pair(self.rehearsal_scale),
                "rehearsal_uavs": None if self.rehearsal_uavs is None else
                (int(self.rehearsal_uavs[0]), int(self.rehearsal_uavs[1]))}
        for k, v in norm.items():
            object.__setattr__(self, k, v)

    @property
    def layout(self) -> Layout:
        return Layout(self.rotate, self.shift, self.random_obstacles, self.moving_obstacles,
                      self.goal_obstacles, self.scatter_obstacles, self.goal_starts)

    @property
    def reward(self) -> RewardConfig:
        return RewardConfig(d_c=self.clearance, k_p=self.proximity[0], d_p=self.proximity[1])

    def check(self) -> None:
        """Refused (UserInputError naming the flag) where a value is out of its domain."""
        check_shift(self.shift, "--shift-layout")
        check_moving(self.moving_obstacles, "--moving-obstacles")
        check_goal_obstacles(self.goal_obstacles, self.random_obstacles, "--goal-obstacles")
        check_scatter(self.scatter_obstacles, self.random_obstacles, "--scatter-obstacles")
        check_goal_starts(self.goal_starts, "--goal-starts")
        check_comm_range(self.comm_range, "--comm-range")
        check_goal_floor(self.goal_floor, "--goal-floor")
        check_sigma(self.sigma, "--sigma")
        check_clearance(self.clearance, RewardConfig().R_s, "--clearance")
        check_proximity(*self.proximity, RewardConfig().R_s, "--proximity")
        if not self.t_max >= 1:
            raise UserInputError(f"--t-max {self.t_max}: expected at least 1 sample per iteration")
        check_lam(self.lam, "--gae-lambda")
        check_lr(self.lr_v, "--critic-lr")


REHEARSAL_FIELDS = ("rehearsal", "rehearsal_scale", "rehearsal_uavs")


def _fields() -> list[dataclasses.Field]:
    return list(dataclasses.fields(StageSettings))


def add_arguments(ap: argparse.ArgumentParser) -> None:
    """Every setting's flag, with its help (and, but for the rehearsal's scale and UAVs, which go with the
    rehearsal, the note that a resume changing it starts a new stage)."""
    for f in _fields():
        s: Setting = f.metadata["setting"]
        note = "" if f.name in REHEARSAL_FIELDS[1:] else f". {NEW_STAGE}"
        kw = dict(s.argparse)
        if kw.get("action") != "store_true":
            kw["default"] = f.default
        ap.add_argument(f"--{s.flag}", dest=f.name, help=s.help + note, **kw)


def from_args(args: argparse.Namespace) -> StageSettings:
    """The settings of parsed command-line arguments (add_arguments' flags)."""
    return StageSettings(**{f.name: getattr(args, f.name) for f in _fields()})


class Rehearsal(NamedTuple):
    """A stage's rehearsal of stage 1's crossing: environments, scale and UAVs (as flags in messages)."""

    n: int
    scale: tuple[float, float]
    uavs: tuple[int, int] | None = None

    def __str__(self) -> str:
        if not self.n:
            return "0"
        u = f", {self.uavs[0]}-{self.uavs[1]} UAVs" if self.uavs is not None else ""
        return f"{self.n} (scale {self.scale[0]:g}-{self.scale[1]:g}{u})"

    def name(self) -> str:
        """Its part of a new stage's name."""
        if not self.n:
            return "norehearse"
        return f"rehearse{self.n}" + (f"u{self.uavs[0]}-{self.uavs[1]}" if self.uavs is not None else "")


def resolve(settings: StageSettings, stage1_scale: tuple[float, float]) -> StageSettings:
    """The settings as a stage records them: the rehearsed crossing's scale stage 1's where not given,
    and no rehearsal scale or UAVs without a rehearsal."""
    r = settings.rehearsal
    given = settings.rehearsal_scale or (float(stage1_scale[0]), float(stage1_scale[1]))
    scale = given if r else (1.0, 1.0)
    return dataclasses.replace(settings, rehearsal_scale=scale,
                               rehearsal_uavs=settings.rehearsal_uavs if r else None)


def rehearsal(settings: StageSettings) -> Rehearsal:
    assert settings.rehearsal_scale is not None, "resolved settings (resolve) carry the rehearsal's scale"
    return Rehearsal(settings.rehearsal, settings.rehearsal_scale, settings.rehearsal_uavs)


def changes(new: StageSettings, old: StageSettings) -> list[tuple[str, Any, Any, str]]:
    """(flag, new value, old value, the new value's part of a stage name) of every setting in which the
    resolved `new` differs from `old`, in the declaration's order (the rehearsal as one, last)."""
    out = []
    for f in _fields():
        if f.name in REHEARSAL_FIELDS:
            continue
        a, b = getattr(new, f.name), getattr(old, f.name)
        if a != b:
            s: Setting = f.metadata["setting"]
            out.append((s.flag, a, b, s.part(a)))
    ra, rb = rehearsal(new), rehearsal(old)
    if ra != rb:
        out.append(("stage2-rehearsal", ra, rb, ra.name()))
    return out


def settings_of(stage: StageSettings) -> StageSettings:
    """The settings part of a stage record (StagePlan), as a plain StageSettings."""
    return StageSettings(**{f.name: getattr(stage, f.name) for f in _fields()})
