"""Learned policies (CACDA-CRL, CACDA-DRL, PPO-NC) as the bench flies them: the actor of a
trainer checkpoint, fed eq. 5's observation at the policy period, its mean action sent as
[vx, wz] (§4.1); PPO-NC's neighbour input reads 0, as in its training, and an actor trained with a
communication range (`train --comm-range`, ours) sees its neighbour saturated at that range, and one
trained with a goal floor (`train --goal-floor`, ours) its goal at least that far, as it trained."""

from __future__ import annotations

import argparse
import hashlib
import json
from pathlib import Path
from typing import Any

import numpy as np
import torch

from cacda_bench.errors import UserInputError
from cacda_bench.policies.files import SELECTED, read_checkpoint
from cacda_bench.policies.network import ARCH_VERSION, ActorCritic
from cacda_bench.task.layout import Layout
from cacda_bench.task.observation import floor_goal, saturate_neighbor

# the actors the bench flies by default: package data (a wheel carries them), one file per method,
# fp32 actor weights with their training record, each checked against SHA256SUMS before it flies
SHIPPED_DIR = Path(__file__).resolve().parent / "shipped"
SUMS = "SHA256SUMS"
# the training runs of a source checkout (records, train.select, experiments' scripts)
POLICY_DIR = Path(__file__).resolve().parents[2] / "experiments" / "train"
METHODS = ("cacda-crl", "cacda-drl", "ppo-nc")
# in POLICY_DIR: {method: run folder} of the runs the shipped actors come from (a method it does not
# name: experiments/train/METHOD)
SHIPPED = "shipped.json"


def policy_files(items: list[str]) -> dict[str, Path]:
    """`--policy METHOD=FILE` arguments as {method: file}, refused (UserInputError naming the
    argument) when malformed or not of a learned method."""
    out: dict[str, Path] = {}
    for item in items:
        m, sep, f = item.partition("=")
        if not sep or not f or m not in METHODS:
            raise UserInputError(f"--policy {item}: expected METHOD=FILE with METHOD one of "
                                 f"{', '.join(METHODS)}")
        out[m] = Path(f)
    return out


def policy_arg(item: str) -> tuple[str, Path]:
    """An argparse `type` for one `--policy METHOD=FILE` (refused as policy_files refuses it)."""
    try:
        ((m, f),) = policy_files([item]).items()
    except UserInputError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
    return m, f


def shipped_policies(methods: tuple[str, ...] | list[str], files: dict[str, Path] | None = None,
                     log: Any = None) -> dict[str, LearnedPolicy]:
    """The policies of `methods` that load (from `files`, else each method's shipped file); each
    refused one is reported through `log` with its reason and left out."""
    out: dict[str, LearnedPolicy] = {}
    for m in methods:
        try:
            out[m] = LearnedPolicy(m, (files or {}).get(m))
        except UserInputError as exc:
            if log is not None:
                log(f"skipped {m}: {exc}")
    return out


def shipped_run(method: str) -> Path:
    """The run folder whose policy the bench flies for `method` by default: its entry in
    POLICY_DIR/shipped.json, else POLICY_DIR/METHOD (UserInputError naming the file if it is bad)."""
    f = POLICY_DIR / SHIPPED
    if not f.is_file():
        return POLICY_DIR / method
    try:
        runs = json.loads(f.read_text())
    except ValueError as exc:
        raise UserInputError(f"{f}: not valid JSON ({exc})") from None
    name = runs.get(method, method) if isinstance(runs, dict) else runs
    if not isinstance(name, str) or not name or Path(name).name != name:
        raise UserInputError(f"{f}: expected {{METHOD: run folder name in {POLICY_DIR.name}/}}, "
                             f"got {name!r} for {method}")
    return POLICY_DIR / name


def run_policy(run: Path) -> Path:
    """A run folder's post-hoc selection (`python -m cacda_bench.train.select`) where there is one,
    else the trainer's in-loop selection."""
    return run / SELECTED if (run / SELECTED).is_file() else run / "policy.pt"


def shipped_sums() -> dict[str, str]:
    """{file name: sha256} of the shipped actors (SHIPPED_DIR/SHA256SUMS, `sha256sum` format)."""
    f = SHIPPED_DIR / SUMS
    try:
        lines = f.read_text().splitlines()
    except OSError as exc:
        raise UserInputError(f"{f}: cannot read the shipped actors' checksums ({exc.strerror}); "
                             "reinstall cacda_bench") from None
    out = {}
    for ln in lines:
        digest, _, name = ln.strip().partition("  ")
        if ln.strip():
            out[name.lstrip("*")] = digest
    return out


def default_checkpoint(method: str) -> Path:
    """The shipped actor of `method` (package data), refused (UserInputError naming the file) when it
    is missing or its bytes differ from SHA256SUMS."""
    f = SHIPPED_DIR / f"{method}.pt"
    listed = shipped_sums().get(f.name)
    how = f"reinstall cacda_bench, or fly another file with --policy {method}=FILE"
    if listed is None:
        raise UserInputError(f"{f}: not listed in {SHIPPED_DIR / SUMS}; {how}")
    if not f.is_file():
        raise UserInputError(f"{f}: the shipped {method} actor is missing; {how}")
    digest = hashlib.sha256(f.read_bytes()).hexdigest()
    if digest != listed:
        raise UserInputError(f"{f}: sha256 {digest[:16]}… differs from {SUMS}'s {listed[:16]}…: the "
                             f"shipped file was changed; {how}")
    return f


def load_policy(path: Path, method: str | None = None) -> tuple[dict[str, Any], ActorCritic]:
    """A shipped stage-2 policy file's record and its actor, refused (UserInputError naming the
    file) when it is not one: unreadable, another `method` (when given), another architecture or
    version, a stage-1 network, or untrained."""
    train_cmd = f"python -m cacda_bench.train {method or 'METHOD'} --out {path.parent}"
    if not path.is_file():
        raise UserInputError(f"{method or 'policy'}: no trained policy at {path}; "
                             f"train it with `{train_cmd}`")
    try:
        ck = read_checkpoint(path)
    except Exception as exc:
        raise UserInputError(f"{path}: not a readable policy checkpoint ({exc})") from None
    if isinstance(ck, dict) and "opt_pi" in ck and "model" in ck:
        raise UserInputError(f"{path}: a training checkpoint (the trainer's state), not a policy: fly its "
                             f"run's selected.pt or policy.pt ({path.parent})")
    if not isinstance(ck, dict) or "actor" not in ck or "network" not in ck:
        raise UserInputError(f"{path}: not a cacda_bench policy checkpoint")
    if method is not None and ck.get("method") != method:
        raise UserInputError(f"{path}: a policy of method {ck.get('method')!r}, not {method!r}")
    net = ck["network"]
    if net.get("arch_version") != ARCH_VERSION or not net.get("lidar"):
        raise UserInputError(f"{path}: network {net} is not the full network of version {ARCH_VERSION}")
    if not str(ck.get("stage")).startswith("stage2"):  # stage2, or stage2_world_lag (train/trainer/)
        raise UserInputError(f"{path}: a {ck.get('stage')} policy; the bench flies stage-2 policies")
    if int(ck.get("samples", 0)) <= 0:
        raise UserInputError(f"{path}: an untrained network (0 training samples); train it with "
                             f"`{train_cmd}`")
    model = ActorCritic(lidar=True, sigma=net["sigma"])
    model.actor.load_state_dict(ck["actor"])
    model.eval()
    return ck, model


def shown_path(path: Path) -> str:
    """A policy file as a reader of the results can find it: a shipped actor by its place in the
    package (the same in a checkout and an installed wheel), another file relative to the repository
    (or else to the working folder) where it lies inside one, absolute otherwise."""
    p = path.resolve()
    pkg = Path(__file__).resolve().parents[1]
    if p.is_relative_to(SHIPPED_DIR):
        return str(p.relative_to(pkg.parent))
    for root in (POLICY_DIR.parents[1], Path.cwd().resolve()):
        if p.is_relative_to(root):
            return str(p.relative_to(root))
    return str(p)


class LearnedPolicy:
    def __init__(self, method: str, path: Path | None = None):
        if method not in METHODS:
            raise UserInputError(f"unknown learned method {method!r}; choose one of {', '.join(METHODS)}")
        self.name = method
        path = path or default_checkpoint(method)
        ck, self.model = load_policy(path, method)
        self.comm = bool(ck.get("comm", True))
        # the range the actor trained to see its neighbour within (None: any distance, as older
        # files)
        self.comm_range = None if ck.get("comm_range") is None else float(ck["comm_range"])
        # the distance the actor trained to see its goal at least (0: as it is, as older files)
        self.goal_floor = float(ck.get("goal_floor") or 0.0)
        self.path = path
        self.samples = int(ck.get("samples", 0))
        self.info: dict[str, Any] = {
            "path": shown_path(path), "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
            "samples": self.samples, "iteration": ck.get("iteration"), "selected": ck.get("selected"),
            "finished": ck.get("finished"), "stage_budget": ck.get("stage_budget"),
            "stage_samples": ck.get("stage_samples"), "comm": self.comm, "comm_range": self.comm_range,
            "goal_floor": self.goal_floor,
            "stage": ck.get("stage"), "motion": ck.get("motion", "unicycle"),
            "visibility": ck.get("visibility", "full"), **Layout.of(ck).fields()}

    @torch.no_grad()
    def act(self, obs: list[dict[str, np.ndarray]]) -> np.ndarray:
        """(n, 2) mean actions for the observations of n UAVs."""
        lidar = torch.from_numpy(np.stack([o["lidar"] for o in obs]))
        nb = [saturate_neighbor(o["neighbor"], self.comm_range) if self.comm else np.zeros(2, np.float32)
              for o in obs]
        low = torch.from_numpy(np.stack([np.concatenate([floor_goal(o["goal"], self.goal_floor), n,
                                                         o["velocity"]])
                                         for o, n in zip(obs, nb, strict=True)]).astype(np.float32))
        return self.model.mean(lidar, low).numpy().astype(float)
