"""Learner versions 2-3 (train/ppo.py, train/distribution.py, train/rollout.py, Sim2D.respawn): the censored
likelihood and its KL, micro-batches that leave the update unchanged, the KL check per minibatch, the
actor's fresh Adam moments per update, dense fields, one critic pass per rollout step, capped evaluations,
and runs of another learner refused."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from cacda_bench.errors import UserInputError
from cacda_bench.policies.files import read_checkpoint, write_compressed
from cacda_bench.policies.network import ActorCritic
from cacda_bench.train import distribution
from cacda_bench.train.ppo import BETA_MAX, Batch, Learner, PPOConfig, update
from cacda_bench.train.rollout import Collector
from cacda_bench.train.sim2d import ACTIVE, PARK, RESPAWN_CLEAR, Sim2D, Sim2DConfig
from cacda_bench.train.trainer import CHECKPOINT, Trainer, evaluate_policy
from tests.tiny import tiny_config

SIGMA = 0.3


def _grid(lo: float, hi: float, n: int = 20000) -> torch.Tensor:
    """The midpoints of n equal cells of [lo, hi] (all inside the box)."""
    return lo + (torch.arange(n, dtype=torch.float64) + 0.5) * (hi - lo) / n


def _integral(f: torch.Tensor, x: torch.Tensor) -> float:
    return float(f.sum() * (x[1] - x[0]))


MEANS = [(0.5, 0.0), (0.999, -0.999), (0.02, 0.7), (1.0, 1.0)]


@pytest.mark.parametrize("mean", MEANS)
def test_censored_likelihood_integrates_to_one_over_the_box(mean: tuple[float, float]) -> None:
    m = torch.tensor([mean], dtype=torch.float64)
    for dim in (0, 1):
        lo, hi = distribution.LOW[dim], distribution.HIGH[dim]
        x = _grid(lo, hi)
        a = torch.zeros(len(x), 2, dtype=torch.float64)
        a[:, dim] = x
        # the other dimension sits inside the box at its mean's clip: subtract its (constant) log-density
        a[:, 1 - dim] = float(np.clip(mean[1 - dim], -0.5, 0.5))
        const = -0.5 * ((a[0, 1 - dim] - mean[1 - dim]) / SIGMA) ** 2 - math.log(SIGMA) - 0.5 * math.log(
            2 * math.pi)
        dens = torch.exp(distribution.log_prob(m.expand(len(x), 2), a, SIGMA) - const)
        ends = a[:2].clone()
        ends[0, dim], ends[1, dim] = lo, hi
        masses = torch.exp(distribution.log_prob(m.expand(2, 2), ends, SIGMA) - const)
        total = _integral(dens, x) + float(masses.sum())
        assert total == pytest.approx(1.0, abs=1e-6)


@pytest.mark.parametrize("pair", [((0.5, 0.0), (0.6, 0.2)), ((0.99, 0.9), (0.9, 0.99)),
                                  ((0.999, -0.99), (0.7, -0.5)), ((0.01, 0.3), (0.2, 0.31))])
def test_censored_kl_equals_numeric_integration_and_never_exceeds_the_gaussians(
        pair: tuple[tuple[float, float], tuple[float, float]]) -> None:
    m1 = torch.tensor([pair[0]], dtype=torch.float64)
    m2 = torch.tensor([pair[1]], dtype=torch.float64)
    numeric = 0.0
    normal = torch.distributions.Normal(torch.tensor(0.0, dtype=torch.float64), 1.0)
    for dim in (0, 1):
        lo, hi = distribution.LOW[dim], distribution.HIGH[dim]
        x = _grid(lo, hi)
        mu1, mu2 = float(m1[0, dim]), float(m2[0, dim])
        lp1 = normal.log_prob((x - mu1) / SIGMA) - math.log(SIGMA)
        lp2 = normal.log_prob((x - mu2) / SIGMA) - math.log(SIGMA)
        numeric += _integral(lp1.exp() * (lp1 - lp2), x)
        cdf = normal.cdf
        for z1, z2 in (((lo - mu1) / SIGMA, (lo - mu2) / SIGMA), ((mu1 - hi) / SIGMA, (mu2 - hi) / SIGMA)):
            p1, p2 = cdf(torch.tensor(z1)), cdf(torch.tensor(z2))
            numeric += float(p1 * torch.log(p1 / p2))
    kl = float(distribution.kl(m1, m2, SIGMA))
    assert kl == pytest.approx(numeric, rel=1e-4, abs=1e-7)
    assert kl <= float(((m1 - m2) ** 2).sum() / (2 * SIGMA**2)) + 1e-12
    assert float(distribution.kl(m1, m1, SIGMA)) == pytest.approx(0.0, abs=1e-12)


def test_a_saturated_mean_keeps_its_gradient_where_the_sample_lands_inside() -> None:
    mean = torch.tensor([[0.9999, 0.0]], requires_grad=True)
    inside = torch.tensor([[0.7, 0.0]])
    distribution.log_prob(mean, inside, SIGMA).sum().backward()
    assert mean.grad is not None
    assert float(mean.grad[0, 0]) == pytest.approx((0.7 - 0.9999) / SIGMA**2, rel=1e-4)
    # at the bound the gradient is the tail's hazard: bounded, and falling as the mean moves past it
    grads = []
    for mu in (0.9, 0.9999, 1.5, 3.0):
        m = torch.tensor([[mu, 0.0]], requires_grad=True)
        distribution.log_prob(m, torch.tensor([[1.0, 0.0]]), SIGMA).sum().backward()
        assert m.grad is not None
        grads.append(float(m.grad[0, 0]))
    assert all(0.0 < g < 4.0 / SIGMA for g in grads) and grads == sorted(grads, reverse=True)
    # version 1 scored the unclipped sample: a sample beyond the bound pulls a saturated mean further up
    assert float(ActorCritic(lidar=False).log_prob(torch.tensor([[0.9999, 0.0]]),
                                                   torch.tensor([[1.4, 0.0]]))) < 0.0


def _batch(n: int, seed: int = 0) -> tuple[ActorCritic, Batch]:
    torch.manual_seed(seed)
    model = ActorCritic(lidar=True)
    lidar = torch.rand(n, 3, 512) * 5.0
    low = torch.randn(n, 6) * 3.0
    with torch.no_grad():
        mean, v = model.mean(lidar, low), model.value(lidar, low)
    action = mean + SIGMA * torch.randn(n, 2)
    return model, Batch(lidar=lidar, low=low, action=action, adv=torch.randn(n), ret=torch.randn(n),
                        mean_old=mean, v_old=v)


def _updated(model: ActorCritic, batch: Batch, cfg: PPOConfig, learner: Learner,
             beta: float = 1.0) -> tuple[dict[str, torch.Tensor], dict[str, float]]:
    """The model after one update (plain SGD: the parameters move by the gradients themselves, where
    Adam's normalisation would magnify float rounding in near-zero gradients)."""
    m = ActorCritic(lidar=True)
    m.load_state_dict(model.state_dict())
    stats = update(m, torch.optim.SGD(m.actor.parameters(), lr=1e-2), torch.optim.SGD(m.critic.parameters(),
                   lr=1e-2), batch, beta, cfg, torch.Generator().manual_seed(3), learner=learner)
    return m.state_dict(), stats


@pytest.mark.parametrize("likelihood", ["censored", "gaussian"])
def test_micro_batches_give_the_update_of_whole_minibatches(likelihood: str) -> None:
    model, batch = _batch(512)
    # KL target small enough that the xi term (nonlinear in the minibatch's KL) is active, the check off
    cfg = PPOConfig(epochs_pi=2, epochs_v=1, minibatch=256, kl_target=1e-9, xi=50.0)
    learner = Learner(likelihood=likelihood, kl_check="epoch")
    whole, s1 = _updated(model, batch, dataclasses.replace(cfg, micro_batch=256), learner)
    micro, s2 = _updated(model, batch, dataclasses.replace(cfg, micro_batch=64), learner)
    assert s1["pi_steps"] == s2["pi_steps"] == 2.0  # the epoch check stopped after the first epoch
    for k in whole:
        assert torch.allclose(whole[k], micro[k], atol=1e-6, rtol=1e-4), k
    assert s1["kl"] == pytest.approx(s2["kl"], rel=1e-4)


def test_the_minibatch_kl_check_stops_before_the_step_that_would_overshoot() -> None:
    model, batch = _batch(512)
    # the batch's own means as pi_old, shifted: every minibatch starts far beyond 4 KL_target
    far = dataclasses.replace(batch, mean_old=batch.mean_old + torch.tensor([0.0, 0.5]))
    cfg = PPOConfig(epochs_pi=3, epochs_v=1, minibatch=256)
    after, stats = _updated(model, far, cfg, Learner(), beta=80.0)
    assert stats["kl_stopped"] == 1.0 and stats["pi_steps"] == 0.0
    assert stats["kl_max_ratio"] > 4.0
    assert all(torch.equal(after[k], model.state_dict()[k]) for k in after if k.startswith("actor"))
    assert stats["beta"] == BETA_MAX  # 80 x 1.5, bounded
    # version 1's check: the whole first epoch stepped, and beta is not bounded
    _, v1 = _updated(model, far, cfg, Learner(kl_check="epoch"), beta=80.0)
    assert v1["pi_steps"] == 2.0 and v1["beta"] == pytest.approx(120.0)
    # within bounds: a tiny beta is raised to the floor
    _, calm = _updated(model, batch, PPOConfig(epochs_pi=1, epochs_v=1, minibatch=256, kl_target=1.0),
                       Learner(), beta=0.011)
    assert calm["beta"] == pytest.approx(0.01)


def _adam_update(model: ActorCritic, batch: Batch, learner: Learner,
                 past: bool) -> tuple[dict[str, torch.Tensor], torch.optim.Adam, dict[str, float]]:
    """The model after one update with Adam, whose moments hold a past update's steps if `past`."""
    m = ActorCritic(lidar=True)
    m.load_state_dict(model.state_dict())
    opt = torch.optim.Adam(m.actor.parameters(), lr=5e-5)
    if past:  # a strong pull, as β·KL's at the end of an update, then the same parameters again
        for _ in range(3):
            opt.zero_grad()
            (100.0 * m.mean(*batch.take(torch.arange(64))).sum()).backward()
            opt.step()
        m.load_state_dict(model.state_dict())
    stats = update(m, opt, torch.optim.SGD(m.critic.parameters(), lr=1e-2), batch, 1.0,
                   PPOConfig(epochs_pi=2, epochs_v=1, minibatch=256), torch.Generator().manual_seed(3),
                   learner=learner)
    return m.state_dict(), opt, stats


def test_fresh_actor_moments_make_each_update_independent_of_the_optimizers_past() -> None:
    model, batch = _batch(512)
    cold, opt, stats = _adam_update(model, batch, Learner(actor_moments="fresh"), past=False)
    warm, opt_warm, _ = _adam_update(model, batch, Learner(actor_moments="fresh"), past=True)
    assert stats["pi_steps"] == 4.0
    assert all(torch.equal(cold[k], warm[k]) for k in cold if k.startswith("actor"))
    assert {float(s["step"]) for s in opt_warm.state.values()} == {4.0}  # the past's 3 steps are gone
    # versions 1-2 carried the moments: the same update then depends on what came before it
    cold, _, _ = _adam_update(model, batch, Learner(actor_moments="carry"), past=False)
    warm, _, _ = _adam_update(model, batch, Learner(actor_moments="carry"), past=True)
    assert not all(torch.equal(cold[k], warm[k]) for k in cold if k.startswith("actor"))


class _RecordingAdam(torch.optim.Adam):
    """Adam that records the step size of each of its steps."""

    def __init__(self, params: object, lr: float) -> None:
        super().__init__(params, lr=lr)  # type: ignore[arg-type]
        self.lrs: list[float] = []

    def step(self, closure: object = None) -> None:  # type: ignore[override]
        self.lrs.append(self.param_groups[0]["lr"])
        super().step()


def test_warmup_grows_the_fresh_step_over_the_first_epoch_and_restores_it() -> None:
    model, batch = _batch(1024)
    cfg = PPOConfig(epochs_pi=2, epochs_v=1, minibatch=256)
    runs = []
    for past in (False, True):
        m = ActorCritic(lidar=True)
        m.load_state_dict(model.state_dict())
        opt = _RecordingAdam(m.actor.parameters(), lr=5e-5)
        if past:  # steps before the update: warm-up starts from fresh moments all the same
            for _ in range(3):
                opt.zero_grad()
                (100.0 * m.mean(*batch.take(torch.arange(64))).sum()).backward()
                opt.step()
            m.load_state_dict(model.state_dict())
            opt.lrs.clear()
        stats = update(m, opt, torch.optim.SGD(m.critic.parameters(), lr=1e-2), batch, 1.0, cfg,
                       torch.Generator().manual_seed(3), learner=Learner(actor_moments="warmup"))
        assert stats["pi_steps"] == 8.0
        # four minibatches an epoch: 1/4, 2/4, 3/4 of lr_θ, then lr_θ; the optimizer keeps lr_θ after
        assert opt.lrs == pytest.approx([1.25e-5, 2.5e-5, 3.75e-5, 5e-5, 5e-5, 5e-5, 5e-5, 5e-5])
        assert opt.param_groups[0]["lr"] == 5e-5
        runs.append(m.state_dict())
    assert all(torch.equal(runs[0][k], runs[1][k]) for k in runs[0] if k.startswith("actor"))


def _idle(respawn: bool) -> tuple[float, Sim2D, Collector, dict]:
    sim = Sim2D(Sim2DConfig(scene="stage1", n_envs=2, lidar=False, max_steps=300, respawn=respawn,
                            scale=(0.3, 0.3)))
    col = Collector(sim, torch.Generator().manual_seed(0))
    torch.manual_seed(0)
    model = ActorCritic(lidar=False)
    with torch.no_grad():  # fly at 0.98 m/s along the start heading (at the goal): the crossing collides
        model.actor.head.weight.zero_()
        model.actor.head.bias[:] = torch.tensor([4.0, 0.0])
    out = col.collect(model, 4000, 0.99, 0.95)
    return 1.0 - out["n"] / out["slots"], sim, col, out


def test_dense_fields_respawn_finished_uavs_at_their_clear_starts() -> None:
    idle_parked, _, _, parked = _idle(False)
    idle_dense, sim, _, dense = _idle(True)
    assert parked["respawned"] == 0 and dense["respawned"] > 0
    assert idle_parked > 0.2 and idle_dense < idle_parked / 3
    # every flying UAV is in the field and sees no parked one as its neighbour
    obs = sim.observation()
    fly = sim.status == ACTIVE
    assert (sim.pos[fly][:, 0] < PARK).all()
    assert float(np.hypot(*obs["neighbor"][fly].T).max()) < 100.0


def test_a_respawned_uav_starts_at_rest_at_its_start_clear_of_the_flyers() -> None:
    sim = Sim2D(Sim2DConfig(scene="stage1", n_envs=1, lidar=True, respawn=True))
    start = sim.env_starts[0, 0].copy()
    sim.pos[0, 0] = sim.env_goals[0, 0]  # UAV 0 has arrived
    sim.status[0, 0] = 1
    sim.pos[0, 1] = start + np.array([RESPAWN_CLEAR / 2, 0.0])  # a flyer stands near its start
    assert not sim.respawn()[0, 0] and sim.pos[0, 0, 0] >= PARK  # parked, waiting
    sim.pos[0, 1] = start + np.array([RESPAWN_CLEAR + 0.1, 0.0])
    assert sim.respawn()[0, 0]
    assert np.array_equal(sim.pos[0, 0], start) and sim.status[0, 0] == ACTIVE
    assert np.all(sim.vel[0, 0] == 0.0) and sim.yaw[0, 0] == sim.env_start_yaw[0, 0]
    assert sim.prev_dist[0, 0] == pytest.approx(np.hypot(*(start - sim.env_goals[0, 0])))
    assert np.all(sim.lidar[0, 0, 0] == sim.lidar[0, 0, -1])  # its first scan over its stack


def test_one_critic_pass_per_rollout_step_and_the_rollouts_own_old_policy() -> None:
    sim = Sim2D(Sim2DConfig(scene="stage2", n_envs=2, max_steps=7, respawn=True))
    torch.manual_seed(0)
    model = ActorCritic(lidar=True)
    rows: list[int] = []
    value = model.value

    def counted(lidar: torch.Tensor | None, low: torch.Tensor) -> torch.Tensor:
        rows.append(len(low))
        return value(lidar, low)

    model.value = counted  # type: ignore[method-assign]
    out = Collector(sim, torch.Generator().manual_seed(0)).collect(model, 300, 0.99, 0.95)
    # every sample valued once, plus the UAVs flying at each time cap (7 steps) and at the batch's end
    caps = -(-out["n"] // (7 * 24)) + 1
    assert out["n"] <= sum(rows) <= out["n"] + caps * 24
    with torch.no_grad():
        lidar, low = torch.from_numpy(out["lidar"]), torch.from_numpy(out["low"])
        assert np.allclose(out["mean_old"], model.mean(lidar, low).numpy(), atol=1e-5)
        assert np.allclose(out["v_old"], value(lidar, low).numpy(), atol=1e-5)


def test_model_selection_episodes_end_at_their_time_cap() -> None:
    model = ActorCritic(lidar=False)
    with torch.no_grad():  # stands still: no UAV arrives
        model.actor.head.bias[:] = torch.tensor([-30.0, 0.0])
    res = evaluate_policy(model, "stage1", lidar=False, comm=True, n_envs=1, max_steps=5000)
    legs = [np.hypot(*np.subtract(u.goal, u.start)) for u in Sim2D(Sim2DConfig(scene="stage1", n_envs=1,
                                                                              lidar=False)).scene.uavs]
    assert res["timeout_rate"] == 1.0
    assert res["steps"] == math.ceil((2.0 * max(legs) + 10.0) / 0.1) < 5000


def test_a_run_of_another_learner_is_refused_naming_it(tmp_path: Path) -> None:
    cfg = tiny_config(budget=400)
    Trainer(cfg, tmp_path).run()
    ck = read_checkpoint(tmp_path / CHECKPOINT)
    with pytest.raises(UserInputError, match="--likelihood gaussian differs from the run's learner"):
        Trainer(dataclasses.replace(cfg, budget=800, learner=Learner(likelihood="gaussian")),
                tmp_path).load(tmp_path / CHECKPOINT)
    # older versions resume as the version-4 runs they are: a version-2 run (no actor_moments rule)
    # carried its moments, a version-3 run names its fresh ones
    rules = {k: v for k, v in ck["learner"].items() if k != "actor_moments"}
    for version, learner, moments in ((2, rules, "carry"), (3, {**rules, "actor_moments": "fresh"}, "fresh")):
        write_compressed({**ck, "learner_version": version, "learner": learner}, tmp_path / CHECKPOINT)
        with pytest.raises(UserInputError, match="--actor-moments warmup differs from the run's learner"):
            Trainer(dataclasses.replace(cfg, budget=800), tmp_path).load(tmp_path / CHECKPOINT)
        t = Trainer(dataclasses.replace(cfg, budget=800, learner=Learner(actor_moments=moments)), tmp_path)
        t.load(tmp_path / CHECKPOINT)
        assert t.iteration == ck["iteration"]
    for key in ("learner_version", "learner"):
        ck.pop(key)
    write_compressed(ck, tmp_path / CHECKPOINT)
    with pytest.raises(UserInputError, match=f"{tmp_path}: a run of learner version 1"):
        Trainer(dataclasses.replace(cfg, budget=800), tmp_path).load(tmp_path / CHECKPOINT)


def test_unknown_learner_rules_are_refused_by_flag() -> None:
    with pytest.raises(UserInputError, match="--fields 'sparse'"):
        Learner(fields="sparse")
    with pytest.raises(UserInputError, match="--actor-moments 'reset'"):
        Learner(actor_moments="reset")
