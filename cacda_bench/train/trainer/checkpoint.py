"""Checkpoints and policy files: atomic saves, the exact resume (the run's learner, network and schema
checked, the recorded stages read back, a changed setting starting a new stage), the selected actor kept."""

from __future__ import annotations

import dataclasses
import json
import logging
from pathlib import Path
from typing import Any

import torch

from cacda_bench.errors import UserInputError
from cacda_bench.policies.files import SELECTED, read_checkpoint, write_compressed
from cacda_bench.policies.network import ARCH_VERSION, ActorCritic
from cacda_bench.train.ppo import Learner
from cacda_bench.train.settings import (
    changes,
    resolve,
    settings_of,
)
from cacda_bench.train.trainer.config import CHECKPOINT, CHECKPOINT_SCHEMA, LEARNER_VERSION, METRICS
from cacda_bench.train.trainer.curriculum import stage_record
from cacda_bench.train.trainer.state import TrainerState

log = logging.getLogger(__name__)


def learner_2_to_3(ck: dict[str, Any]) -> dict[str, Any]:
    """A learner-version-2 run is a version-3 run whose actor carries its Adam moments across updates
    (Learner.actor_moments "carry", version 3's only change): it resumes under that rule."""
    return {**ck, "learner_version": 3, "learner": {**ck["learner"], "actor_moments": "carry"}}


def learner_3_to_4(ck: dict[str, Any]) -> dict[str, Any]:
    """A learner-version-3 run is a version-4 run under Learner.actor_moments "fresh" (version 4's only
    change is the "warmup" rule and its default), which its record already names: it resumes so."""
    return {**ck, "learner_version": 4}


class Checkpoints(TrainerState):
    def _collector_states(self) -> list[dict[str, Any]]:
        if self.workers:
            import ray

            return list(ray.get([w.state_dict.remote() for w in self.workers]))
        return [c.state_dict(with_generator=False) for c in self.collectors]

    def _load_collector_states(self, states: list[dict[str, Any]]) -> None:
        if self.workers:
            import ray

            if len(states) != len(self.workers):
                raise UserInputError(f"checkpoint has {len(states)} rollout workers, this run "
                                     f"{len(self.workers)}")
            ray.get([w.load_state_dict.remote(st) for w, st in zip(self.workers, states, strict=True)])
        else:
            if len(states) != len(self.collectors):
                raise UserInputError(f"checkpoint of a {len(states)}-worker Ray run; resume it with "
                                     "--backend ray")
            for c, state in zip(self.collectors, states, strict=True):
                c.load_state_dict(state)

    def _atomic_save(self, obj: dict[str, Any], name: str) -> None:
        (self.out / name).parent.mkdir(parents=True, exist_ok=True)
        write_compressed(obj, self.out / name)

    @torch.no_grad()

    def _save_policy(self, name: str, actor: dict[str, torch.Tensor] | None = None,
                     selected: dict[str, Any] | None = None) -> None:
        """The shipped policy: the stage's best evaluated actor (the current one without
        evaluations), float32, with how far the run had got; or `actor` as `selected` (snapshots)."""
        st = self.stages[self.stage_idx]
        if actor is None:
            actor = self.best["actor"] if self.best is not None else self.model.actor.state_dict()
            selected = ({"iteration": self.best["iteration"], "samples": self.best["samples"],
                         "score": self.best["score"]} if self.best is not None
                        else {"iteration": self.iteration, "samples": self.samples, "score": None})
        self._atomic_save({"method": self.cfg.method, "stage": st.name, "schema": CHECKPOINT_SCHEMA,
                           "learner_version": LEARNER_VERSION,
                           "network": self.model.describe(), "comm": st.comm, "comm_range": st.comm_range,
                           "goal_floor": st.goal_floor,
                           "motion": st.motion, "visibility": st.visibility,
                           "scale": list(st.scale), "rehearsal": st.rehearsal,
                           "rehearsal_scale": list(st.crossing_scale),
                           "rehearsal_uavs": None if st.rehearsal_uavs is None else list(st.rehearsal_uavs),
                           **st.layout.fields(),
                           "actor": actor,
                           "samples": self.samples,
                           "iteration": self.iteration,
                           "selected": selected, "stage_budget": st.budget,
                           "stage_samples": self.stage_samples,
                           "finished": self.stage_samples >= st.budget}, name)

    def save(self) -> None:
        (self.out / SELECTED).unlink(missing_ok=True)  # chosen among fewer iterations than now exist
        best = self.best
        if self.stages[self.stage_idx].lidar:
            # what the bench can fly, as far as the run has got; written first, and the selected
            # actor lives there only (the checkpoint keeps its score and iteration)
            self._save_policy("policy.pt")
            if best is not None:
                best = {k: v for k, v in best.items() if k not in ("actor", "critic")}
                best["actor_in"] = "policy.pt"
        self._atomic_save({
            "method": self.cfg.method, "schema": CHECKPOINT_SCHEMA, "learner_version": LEARNER_VERSION,
            "learner": dataclasses.asdict(self.cfg.learner), "config": self.cfg.to_json(self.stages),
            "network": self.model.describe(),
            "stage_idx": self.stage_idx, "iteration": self.iteration, "samples": self.samples,
            "stage_samples": self.stage_samples, "beta": self.beta,
            "model": self.model.state_dict(), "opt_pi": self.opt_pi.state_dict(),
            "opt_v": self.opt_v.state_dict(), "collector": self._collector_states(),
            "episode_count": self._episode_count,
            "torch_rng": torch.get_rng_state(), "gen": self.gen.get_state(),
            "np_rng": self.rng.bit_generator.state, "best": best,
        }, CHECKPOINT)

    def _load_best(self, best: dict[str, Any] | None, path: Path) -> dict[str, Any] | None:
        """The checkpoint's selected actor, from `policy.pt` where `save` left it there."""
        if best is None or "actor_in" not in best:
            return best
        policy = path.parent / best["actor_in"]
        try:
            pol = read_checkpoint(policy)
        except (OSError, EOFError, RuntimeError) as exc:
            raise UserInputError(f"{policy}: the run's selected actor is unreadable ({exc})") from None
        if pol.get("selected", {}).get("iteration") != best["iteration"]:
            # only after a crash between the two writes: selection starts again from here
            log.warning("%s: selected iteration %s, the checkpoint's %s; model selection restarts",
                        policy, pol.get("selected", {}).get("iteration"), best["iteration"])
            return None
        return {k: v for k, v in best.items() if k != "actor_in"} | {"actor": pol["actor"]}

    def load(self, path: Path, keep_learner: bool = False) -> None:
        """Resume from the checkpoint at `path`: exactly, under the run's own learner rules, which the
        config must repeat (`keep_learner`: this config's rules instead, for a probe that branches
        one start under several)."""
        try:
            ck = read_checkpoint(path)
        except FileNotFoundError:
            raise UserInputError(f"{path}: no checkpoint to resume from") from None
        except Exception as exc:  # truncated or not a torch file
            raise UserInputError(f"{path}: not a readable checkpoint ({type(exc).__name__}: {exc})") from None
        if not isinstance(ck, dict) or "method" not in ck or "model" not in ck:
            raise UserInputError(f"{path}: not a cacda_bench training checkpoint")
        if ck["method"] != self.cfg.method:
            raise UserInputError(f"{path}: checkpoint of method {ck['method']!r}, not {self.cfg.method!r}")
        version = int(ck.get("learner_version", 1))
        for old, migrate in ((2, learner_2_to_3), (3, learner_3_to_4)):
            if version == old:
                ck = migrate(ck)
                version = old + 1
        if version != LEARNER_VERSION:
            raise UserInputError(f"{path.parent}: a run of learner version {version}; this code trains "
                                 f"with learner version {LEARNER_VERSION} (train/trainer/config.py "
                                 "LEARNER_VERSION) and resumes only its own runs: start a new run in another "
                                 "folder")
        schema = int(ck.get("schema", 1))
        if schema != CHECKPOINT_SCHEMA:
            raise UserInputError(f"{path}: checkpoint schema {schema}, which this code cannot read "
                                 f"(it reads schema {CHECKPOINT_SCHEMA})")
        run_learner = Learner(**ck["learner"])
        if run_learner != self.cfg.learner and not keep_learner:
            asked = [f"--{k.replace('_', '-')} {v}" for k, v in dataclasses.asdict(self.cfg.learner).items()
                     if v != getattr(run_learner, k)]
            raise UserInputError(f"{path}: {', '.join(asked)} differs from the run's learner "
                                 f"{dataclasses.asdict(run_learner)}; a run keeps its learner's rules")
        if ck["network"].get("arch_version") != ARCH_VERSION:
            raise UserInputError(f"{path}: network version {ck['network'].get('arch_version')} "
                                 f"differs from this code's {ARCH_VERSION}")
        if ck["config"]["seed"] != self.cfg.seed or ck["config"]["n_envs"] != self.cfg.n_envs:
            raise UserInputError(f"{path}: checkpoint seed/envs {ck['config']['seed']}/"
                                 f"{ck['config']['n_envs']} differ from the requested "
                                 f"{self.cfg.seed}/{self.cfg.n_envs}")
        old_budget = int(ck["config"]["budget"])
        if self.cfg.budget < old_budget:
            raise UserInputError(f"{path}: --budget {self.cfg.budget} is below the checkpoint's "
                                 f"{old_budget}; a resume may only extend a run")
        # the recorded stages stand; a larger budget extends the last stage only
        self.stages = [stage_record(s) for s in ck["config"]["stages"]]
        recorded = tuple(ck["config"].get("stage1_scale", (1.0, 1.0)))
        if tuple(self.cfg.stage1_scale) != recorded:
            raise UserInputError(f"{path}: --stage1-scale {' '.join(map(str, self.cfg.stage1_scale))} "
                                 f"differs from the run's {' '.join(map(str, recorded))}")
        stage_idx, stage_samples = int(ck["stage_idx"]), int(ck["stage_samples"])
        last = self.stages[-1]
        requested = resolve(self.cfg.stage, self.cfg.stage1_scale)
        changed = changes(requested, settings_of(last))
        if changed:
            # the current stage ends where it is; the rest of the budget is a new stage in these settings
            if stage_idx != len(self.stages) - 1 or self.cfg.budget <= int(ck["samples"]):
                flag, new, was, _ = changed[0]
                raise UserInputError(
                    f"{path}: --{flag} {new} differs from the run's {was}; "
                    f"a run changes its {flag} model only in its last stage and for a --budget above "
                    f"the {int(ck['samples'])} samples it has")
            self.stages[-1] = dataclasses.replace(last, budget=stage_samples)
            self.stages.append(dataclasses.replace(
                last, name="_".join([last.name, *(part for _, _, _, part in changed)]),
                budget=self.cfg.budget - int(ck["samples"]), carry=bool(self.cfg.carry_optimizer),
                **dataclasses.asdict(requested)))
        elif self.cfg.carry_optimizer and not self.stages[-1].carry:
            raise UserInputError(f"{path}: --carry-optimizer, but this resume starts no new stage (every "
                                 f"setting is the run's stage {self.stages[-1].name}'s); it applies to the "
                                 "stage a resume with another setting starts")
        if not changed and self.cfg.budget > old_budget:
            last = self.stages[-1]
            self.stages[-1] = dataclasses.replace(last, budget=last.budget + self.cfg.budget - old_budget)
        self.stage_idx = int(ck["stage_idx"])
        if ck["network"]["lidar"] != self.stages[self.stage_idx].lidar:
            raise UserInputError(f"{path}: network {ck['network']} does not match stage "
                                 f"{self.stages[self.stage_idx].name}")
        net = ck["network"]
        self.model = ActorCritic(lidar=net["lidar"], sigma=net["sigma"]).to(self.cfg.device)
        self._build_stage(fresh_model=False)
        self.model.load_state_dict(ck["model"])
        self.opt_pi.load_state_dict(ck["opt_pi"])
        self.opt_v.load_state_dict(ck["opt_v"])
        self._set_critic_lr()
        # checkpoints written before the rollout/learner split hold one local collector's state
        self._load_collector_states(ck.get("collector") or [{"sim": ck["sim"], "ep_return": ck["ep_return"]}])
        self._episode_count = int(ck["episode_count"])
        self.iteration, self.samples = int(ck["iteration"]), int(ck["samples"])
        self.stage_samples, self.beta = int(ck["stage_samples"]), float(ck["beta"])
        torch.set_rng_state(ck["torch_rng"])
        self.gen.set_state(ck["gen"])
        self.rng.bit_generator.state = ck["np_rng"]
        self.best = self._load_best(ck.get("best"), path)
        # metrics beyond the checkpoint belong to an interrupted iteration: drop them
        mpath = self.out / METRICS
        if mpath.exists():
            rows = [r for r in mpath.read_text().splitlines()
                    if r and json.loads(r)["iteration"] <= self.iteration]
            mpath.write_text("".join(r + "\n" for r in rows))
