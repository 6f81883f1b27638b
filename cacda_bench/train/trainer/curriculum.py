"""The curriculum: the stages of a run (StagePlan: a stage's identity and its settings), the new run's plan, a
recorded stage read back, and the 2-D simulator of a stage."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from cacda_bench.errors import UserInputError
from cacda_bench.task.layout import FIXED_LAYOUT, Layout
from cacda_bench.train.settings import (
    StageSettings,
    resolve,
)
from cacda_bench.train.sim2d import (
    Sim2DConfig,
)

if TYPE_CHECKING:
    from cacda_bench.train.trainer.config import TrainConfig

METHODS = ("cacda-crl", "cacda-drl", "ppo-nc")
ROTATED_EVALS = 4  # mean-action episodes per model-selection evaluation of a stage with a moved layout


def sim_config(st: StagePlan, cfg: TrainConfig) -> Sim2DConfig:
    """The 2-D simulator of stage `st`'s own scene (its rehearsed crossing: the same with stage 1's scene,
    scale and UAVs, in Trainer._build_stage)."""
    return Sim2DConfig(scene=st.scene, n_envs=cfg.n_envs - st.rehearsal, max_steps=cfg.max_steps,
                       lidar=st.lidar, comm=st.comm, comm_range=st.comm_range, goal_floor=st.goal_floor,
                       collision_terminal=cfg.collision_terminal, motion=st.motion, visibility=st.visibility,
                       seed=cfg.seed, scale=st.scale, reward=st.reward, respawn=cfg.learner.fields == "dense",
                       **st.layout.fields())


def mean_action_envs(layout: Layout, uavs: tuple[int, int] | None = None) -> int:
    """Mean-action episodes of a model-selection evaluation: one in a fixed layout with every UAV;
    ROTATED_EVALS where the layout is turned or shifted or the obstacle field redrawn or crossed by
    random movers, or where each episode flies its own subset of the UAVs (`uavs`; the same draws,
    from the evaluation's fixed seed, every time)."""
    return ROTATED_EVALS if layout.moved or uavs is not None else 1


@dataclass(frozen=True, kw_only=True)
class StagePlan(StageSettings):
    """A stage: its identity (name, scene, network, budget, stage 1's scale, whether it carries the stage
    before's beta and Adam moments) and its settings (train/settings.py), recorded flat in config.json and
    the checkpoint (a setting missing from an older record reads as its default, the paper's)."""

    name: str  # "stage1" | "stage2", and a resume's new stages "<stage>_<changes>"
    scene: str
    lidar: bool
    comm: bool
    budget: int  # samples
    scale: tuple[float, float] = (1.0, 1.0)  # Sim2DConfig.scale of stage 1's crossing (ours)
    # the stage begins with the stage before's KL coefficient beta and Adam moments (ours, a stage that a
    # resume with --carry-optimizer starts); else with Table 2's beta0 and fresh moments
    carry: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
        object.__setattr__(self, "scale", (float(self.scale[0]), float(self.scale[1])))

    @property
    def crossing_scale(self) -> tuple[float, float]:
        """The rehearsed crossing's scale (a stage record always resolves it: train/settings.py resolve)."""
        return self.rehearsal_scale or (1.0, 1.0)


def plan(method: str, budget: int, stage: StageSettings | None = None,
         stage1_scale: tuple[float, float] = (1.0, 1.0)) -> list[StagePlan]:
    """The stages of a new run: CRL's stage 1 (no LiDAR, the crossing scaled by `stage1_scale`) and the
    obstacle-field stage 2 (every method), each with `stage`'s settings (resolved: train/settings.py); the
    layout and the rehearsal apply to stage 2 only."""
    stage = stage or StageSettings()
    moved = dataclasses.asdict(resolve(stage, stage1_scale))
    if method == "cacda-crl":
        half = budget // 2
        first = dataclasses.asdict(resolve(dataclasses.replace(stage, rehearsal=0, **FIXED_LAYOUT.fields()),
                                           stage1_scale))
        return [StagePlan(name="stage1", scene="stage1", lidar=False, comm=True, budget=half,
                          scale=stage1_scale, **first),
                StagePlan(name="stage2", scene="stage2", lidar=True, comm=True, budget=budget - half,
                          **moved)]
    if method == "cacda-drl":
        return [StagePlan(name="stage2", scene="stage2", lidar=True, comm=True, budget=budget, **moved)]
    if method == "ppo-nc":
        return [StagePlan(name="stage2", scene="stage2", lidar=True, comm=False, budget=budget, **moved)]
    raise UserInputError(f"unknown method {method!r}; choose one of {', '.join(METHODS)}")


def stage_record(s: dict[str, Any]) -> StagePlan:
    """A stage as config.json and the checkpoint record it (every learner-version-2 record holds every
    setting; JSON's lists read back as tuples)."""
    return StagePlan(**s)
