"""The trainer: GAE, the KL-penalty update, the 2-D LiDAR against the bench, smoke run, resume."""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch

from cacda_bench.errors import UserInputError
from cacda_bench.policies.files import read_checkpoint
from cacda_bench.policies.network import ActorCritic, expand_partial
from cacda_bench.sensors.lidar import DECIMATION, Lidar
from cacda_bench.sim.world import Sim
from cacda_bench.train.ppo import (
    Batch,
    PPOConfig,
    adapt_beta,
    explained_variance,
    gae,
    kl_penalty_loss,
    update,
)
from cacda_bench.train.settings import StageSettings
from cacda_bench.train.sim2d import Sim2D, Sim2DConfig, _squares, cast
from cacda_bench.train.trainer import CHECKPOINT, TrainConfig, Trainer, evaluate_policy
from tests.tiny import configured, load_experiment


def _gae_loop(r, v, nv, term, cut, gamma, lam):
    T, M = r.shape
    adv = np.zeros_like(r)
    ret = np.zeros_like(r)
    for m in range(M):
        a = g = 0.0
        for t in reversed(range(T)):
            if term[t, m]:
                a = r[t, m] - v[t, m]
                g = r[t, m]
            elif cut[t, m]:
                a = r[t, m] + gamma * nv[t, m] - v[t, m]
                g = r[t, m] + gamma * nv[t, m]
            else:
                a = r[t, m] + gamma * nv[t, m] - v[t, m] + gamma * lam * a
                g = r[t, m] + gamma * g
            adv[t, m], ret[t, m] = a, g
    return adv, ret


def test_gae_matches_a_plain_loop() -> None:
    rng = np.random.default_rng(0)
    T, M = 40, 7
    r, v, nv = rng.normal(size=(3, T, M))
    term = rng.random((T, M)) < 0.05
    cut = (rng.random((T, M)) < 0.05) & ~term
    cut[-1] |= ~term[-1]
    got = gae(r, v, nv, term, cut, 0.99, 0.95)
    want = _gae_loop(r, v, nv, term, cut, 0.99, 0.95)
    assert got[0] == pytest.approx(want[0], abs=1e-12)
    assert got[1] == pytest.approx(want[1], abs=1e-12)


def test_kl_penalty_loss_by_hand() -> None:
    ratio = torch.tensor([1.1, 0.9])
    adv = torch.tensor([2.0, -1.0])
    # KL below 2 KL_target: no hinge. mean(ρA) = (2.2 - 0.9)/2 = 0.65; loss = -0.65 + β KL
    kl = torch.tensor(0.001)
    assert float(kl_penalty_loss(ratio, adv, kl, 1.5, 50.0, 15e-4)) == pytest.approx(-0.65 + 0.0015)
    # above: the hinge adds ξ (KL - 2 KL_target)^2 = 50 * (0.004 - 0.003)^2 = 5e-5
    kl = torch.tensor(0.004)
    assert float(kl_penalty_loss(ratio, adv, kl, 1.0, 50.0, 15e-4)) == pytest.approx(-0.65 + 0.004 + 5e-5)


def test_beta_adaptation_lines_22_to_27() -> None:
    cfg = PPOConfig()
    assert adapt_beta(2.1 * cfg.kl_target, 1.0, cfg) == pytest.approx(1.5)
    assert adapt_beta(0.4 * cfg.kl_target, 1.0, cfg) == pytest.approx(1.0 / 1.5)
    assert adapt_beta(1.0 * cfg.kl_target, 1.0, cfg) == 1.0


def test_explained_variance_by_hand() -> None:
    target = torch.tensor([1.0, 3.0, -2.0, 6.0])
    assert explained_variance(target.clone(), target) == pytest.approx(1.0)
    assert explained_variance(torch.full((4,), float(target.mean())), target) == pytest.approx(0.0)
    noise = torch.tensor([0.5, -0.5, 0.5, -0.5])
    assert explained_variance(target + noise, target) == pytest.approx(
        1.0 - float(noise.var()) / float(target.var()))
    assert math.isnan(explained_variance(target, torch.ones(4)))


def test_update_reports_the_critics_explained_variance_before_it_fits_the_batch() -> None:
    torch.manual_seed(0)
    model = ActorCritic(lidar=False)
    n = 512
    low = torch.randn(n, 6) * 5.0
    with torch.no_grad():
        v = model.value(None, low)
    cfg = PPOConfig(epochs_pi=1, epochs_v=3, minibatch=128, bf16=False)

    def run(ret: torch.Tensor) -> dict[str, float]:
        m = ActorCritic(lidar=False)
        m.load_state_dict(model.state_dict())
        with torch.no_grad():
            mean_old, v_old = m.mean(None, low), m.value(None, low)
        batch = Batch(lidar=None, low=low, action=torch.rand(n, 2), adv=torch.randn(n), ret=ret,
                      mean_old=mean_old, v_old=v_old)
        return update(m, torch.optim.Adam(m.actor.parameters(), lr=5e-5),
                      torch.optim.Adam(m.critic.parameters(), lr=1e-3), batch, 1.0, cfg,
                      torch.Generator().manual_seed(1))

    # the returns are the critic's own values: it explained all of them, whatever its epochs did after
    assert run(v.clone())["v_explained_variance"] == pytest.approx(1.0, abs=1e-5)
    noise = torch.randn(n, generator=torch.Generator().manual_seed(2)) * float(v.std())
    assert run(v + noise)["v_explained_variance"] == pytest.approx(
        1.0 - float(noise.var()) / float((v + noise).var()), abs=1e-5)


def test_gaussian_kl_and_log_prob() -> None:
    m = ActorCritic(lidar=False, sigma=0.3)
    a, b = torch.tensor([[0.2, -0.1]]), torch.tensor([[0.5, 0.3]])
    assert float(m.kl(a, b)) == pytest.approx((0.09 + 0.16) / (2 * 0.09))
    lp = float(m.log_prob(a, b))
    ref = sum(-((x - y) ** 2) / (2 * 0.09) - math.log(0.3) - 0.5 * math.log(2 * math.pi)
              for x, y in ((0.2, 0.5), (-0.1, 0.3)))
    assert lp == pytest.approx(ref)


def test_partial_network_expands_to_the_same_function() -> None:
    torch.manual_seed(0)
    p = ActorCritic(lidar=False)
    f = expand_partial(p)
    low, lid = torch.randn(9, 6), torch.rand(9, 3, 512) * 5
    assert torch.allclose(p.mean(None, low), f.mean(lid, low), atol=1e-7)
    assert torch.allclose(p.value(None, low), f.value(lid, low), atol=1e-6)
    out = f.mean(lid, low)
    assert torch.all((out[:, 0] >= 0) & (out[:, 0] <= 1) & (out[:, 1].abs() <= 1))


def test_2d_lidar_equals_the_bench_rangefinders_at_the_same_poses() -> None:
    """Six UAVs placed near stage 2's obstacles and near each other, level, at known headings."""
    poses = np.array([[3.5, 2.0, 0.3], [4.8, 2.6, -1.0], [-2.0, -3.0, 2.0], [-2.5, -1.6, 0.5],
                      [7.0, -1.0, -2.5], [0.0, 3.2, 1.2], [12.0, 0.0, 0.0], [-12.0, 0.0, 3.0],
                      [0.0, -12.0, 1.0], [5.0, -5.5, 0.0], [-5.0, 5.0, -0.7], [0.5, -7.0, 2.2]])
    sim = Sim("stage2", rangefinders=True)
    d = sim.data
    for i, (x, y, th) in enumerate(poses):
        qa = sim.I[i, 0]
        d.qpos[qa:qa + 3] = (x, y, 2.0)
        d.qpos[qa + 3:qa + 7] = (math.cos(th / 2), 0, 0, math.sin(th / 2))
    lidar = Lidar(sim.model, sim.vehicle, sim.n)
    bench = lidar.readings(lidar.rangefinders(d), None)[:, DECIMATION]
    s2 = Sim2D(Sim2DConfig(scene="stage2", n_envs=1))
    sq = np.empty((12, 4, 2))
    _squares(poses[:, :2].copy(), poses[:, 2].copy(), sq)
    out = np.empty(512)
    for i in range(12):
        cast(poses[i, 0], poses[i, 1], poses[i, 2], s2.angles, 5.0, s2.kind, s2.circ, s2.verts,
             s2.start, s2.bound, sq, i, out)
        assert out == pytest.approx(bench[i].astype(float), abs=2e-6), i
    assert (bench < 5.0).sum() > 300  # the poses do see obstacles and UAVs


def test_mean_action_evaluation_beside_the_stochastic_policy() -> None:
    torch.manual_seed(0)
    m = ActorCritic(lidar=False)
    det = [evaluate_policy(m, "stage1", lidar=False, comm=True, n_envs=1, max_steps=50) for _ in range(2)]
    sto = evaluate_policy(m, "stage1", lidar=False, comm=True, n_envs=1, max_steps=50, deterministic=False)
    assert det[0] == det[1]
    for r in (det[0], sto):
        total = r["success_rate"] + r["collision_rate"] + r["timeout_rate"]
        assert total == pytest.approx(1.0)


def _cfg(method: str = "cacda-crl", budget: int = 3200) -> TrainConfig:
    return TrainConfig(method=method, budget=budget, n_envs=2, checkpoint_every_iter=1,
                       stage=StageSettings(t_max=400), ppo=PPOConfig(epochs_pi=3, epochs_v=4))


def test_smoke_run_writes_its_files_and_the_value_loss_falls(tmp_path: Path) -> None:
    from cacda_bench.train.__main__ import main

    out = tmp_path / "run"
    rc = main(["cacda-drl", "--budget", "1600", "--t-max", "400", "--envs", "2", "--out", str(out),
               "--quiet", "--checkpoint-every-iter", "1", "--precision", "fp32"])
    assert rc == 0
    for f in ("config.json", "metrics.jsonl", "checkpoint.pt", "policy.pt", "curve.png"):
        assert (out / f).is_file(), f
    rows = [json.loads(r) for r in (out / "metrics.jsonl").read_text().splitlines()]
    assert len(rows) >= 4
    assert all(r["v_loss"] < r["v_loss_first_epoch"] for r in rows)
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["stage"]["t_max"] == 400 and cfg["sim2d"]["tau_v"] > 0
    assert cfg["ppo"]["bf16"] is False  # the precision asked for is the one recorded


def test_stop_at_iteration_checkpoints_there_and_refuses_an_iteration_already_past(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from cacda_bench.train.__main__ import main

    out = tmp_path / "run"
    args = ["cacda-drl", "--budget", "1600", "--t-max", "400", "--envs", "2", "--out", str(out), "--quiet",
            "--precision", "fp32"]
    assert main([*args, "--stop-at-iteration", "2"]) == 0
    assert read_checkpoint(out / CHECKPOINT)["iteration"] == 2  # before the budget's 4 iterations
    assert (out / "metrics.jsonl").read_text().count("\n") == 2
    assert main([*args, "--resume", "--stop-at-iteration", "1"]) == 2
    assert "--stop-at-iteration 1: the run is at iteration 2 already" in capsys.readouterr().err
    assert read_checkpoint(out / CHECKPOINT)["iteration"] == 2  # nothing lost


def test_a_resume_keeps_the_runs_precision_unless_another_is_asked_for(tmp_path: Path) -> None:
    """--precision auto picks by the machine for a new run, but a resume computes as the run did, so that
    it stays exact on a machine whose choice differs (both precisions, so either machine's auto is passed
    over once); an explicit --precision switches."""
    from cacda_bench.train.__main__ import main

    def recorded(out: Path) -> bool:
        return bool(json.loads((out / "config.json").read_text())["ppo"]["bf16"])

    def args(out: Path) -> list[str]:  # 100-sample iterations: bfloat16 is emulated, slowly, on most CPUs
        return ["cacda-drl", "--budget", "400", "--t-max", "100", "--envs", "2", "--out", str(out),
                "--quiet"]

    for precision in ("bf16", "fp32"):
        out = tmp_path / precision
        assert main([*args(out), "--precision", precision, "--stop-at-iteration", "1"]) == 0
        assert main([*args(out), "--resume", "--stop-at-iteration", "2"]) == 0  # --precision auto
        assert recorded(out) is (precision == "bf16")
    assert main([*args(tmp_path / "fp32"), "--resume", "--precision", "bf16",
                 "--stop-at-iteration", "3"]) == 0
    assert recorded(tmp_path / "fp32") is True


def test_resume_continues_exactly(tmp_path: Path) -> None:
    cfg = dataclasses.replace(_cfg(budget=4000), eval_every=2, max_steps=40)  # selections in both stages
    a = Trainer(cfg, tmp_path / "a")
    a.run()
    b = Trainer(cfg, tmp_path / "b")
    b.run(max_iterations=a.iteration // 2 + 2)  # stops inside stage 2 of the curriculum
    assert b.stage_idx == 1 and b.best is not None
    b2 = Trainer(cfg, tmp_path / "b")
    b2.load(tmp_path / "b" / CHECKPOINT)
    assert b2.best is not None and b2.best["iteration"] == b.best["iteration"]  # its actor from policy.pt
    b2.run()
    assert (a.iteration, a.samples) == (b2.iteration, b2.samples)
    sa, sb = a.model.state_dict(), b2.model.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)
    pa, pb = read_checkpoint(tmp_path / "a" / "policy.pt"), read_checkpoint(tmp_path / "b" / "policy.pt")
    assert pa["selected"] == pb["selected"]
    assert all(torch.equal(pa["actor"][k], pb["actor"][k]) for k in pa["actor"])
    assert (tmp_path / "a" / "metrics.jsonl").read_text().count("\n") == \
        (tmp_path / "b" / "metrics.jsonl").read_text().count("\n")


def test_resume_refuses_bad_checkpoints(tmp_path: Path) -> None:
    t = Trainer(_cfg(), tmp_path / "x")
    with pytest.raises(UserInputError, match="no checkpoint"):
        t.load(tmp_path / "x" / CHECKPOINT)
    t.run(max_iterations=1)
    other = Trainer(_cfg("ppo-nc"), tmp_path / "x")
    with pytest.raises(UserInputError, match="method 'cacda-crl', not 'ppo-nc'"):
        other.load(tmp_path / "x" / CHECKPOINT)
    lagged = Trainer(configured(_cfg(), motion="world_lag"), tmp_path / "x")
    with pytest.raises(UserInputError, match=r"x/checkpoint.pt: --motion world_lag differs from the run's "
                                             r"unicycle; .*last stage"):  # CRL is in stage 1 of 2
        lagged.load(tmp_path / "x" / CHECKPOINT)
    broken = tmp_path / "broken.pt"
    broken.write_bytes((tmp_path / "x" / CHECKPOINT).read_bytes()[:1000])
    with pytest.raises(UserInputError, match="not a readable checkpoint"):
        Trainer(_cfg(), tmp_path / "y").load(broken)
    shutil.rmtree(tmp_path / "x")


def test_ray_rollout_workers_train_and_resume_exactly(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    import dataclasses

    cfg = dataclasses.replace(_cfg("cacda-drl", 1600), backend="ray", ray_workers=2, n_envs=2)
    a = Trainer(cfg, tmp_path / "a")
    a.run()
    b = Trainer(cfg, tmp_path / "b")
    b.run(max_iterations=2)
    b2 = Trainer(cfg, tmp_path / "b")
    b2.load(tmp_path / "b" / CHECKPOINT)
    b2.run()
    assert a.iteration == b2.iteration >= 3
    sa, sb = a.model.state_dict(), b2.model.state_dict()
    assert all(torch.equal(sa[k], sb[k]) for k in sa)


def test_sigterm_leaves_the_last_checkpoint_and_metrics_intact(tmp_path: Path) -> None:
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "t"
    p = subprocess.Popen([sys.executable, "-m", "cacda_bench.train", "cacda-crl", "--budget", "10000000",
                          "--t-max", "400", "--envs", "2", "--out", str(out), "--quiet",
                          "--checkpoint-every-iter", "1"])
    for _ in range(600):
        if (out / "metrics.jsonl").exists() and (out / "metrics.jsonl").read_text().count("\n") >= 3:
            break
        time.sleep(0.1)
    p.send_signal(signal.SIGTERM)
    assert p.wait(timeout=120) == 0
    ck = read_checkpoint(out / CHECKPOINT)
    rows = (out / "metrics.jsonl").read_text().splitlines()
    assert ck["iteration"] == len(rows) >= 3
    t = Trainer(_cfg("cacda-crl", 10_000_000), out)
    t.load(out / CHECKPOINT)  # resumable
    assert t.iteration == ck["iteration"]


def _one_uav(motion: str) -> Sim2D:
    sim = Sim2D(Sim2DConfig(scene="stage1", n_envs=1, lidar=False, motion=motion))
    sim.pos[0] = sim.starts + 1000.0 * np.arange(sim.N)[:, None]  # far apart: no collisions
    return sim


def test_world_lag_motion_equals_the_unicycle_in_straight_flight_and_slides_outward_in_turns() -> None:
    uni, lag = _one_uav("unicycle"), _one_uav("world_lag")
    straight = np.zeros((1, uni.N, 2))
    straight[..., 0] = 0.8
    for _ in range(30):
        uni.step(straight)
        lag.step(straight)
    np.testing.assert_allclose(lag.pos, uni.pos, atol=1e-9)
    np.testing.assert_allclose(lag.vel, uni.vel, atol=1e-9)
    turn = straight.copy()
    turn[..., 1] = 0.8  # rad/s, to the left
    for _ in range(40):  # 4 s: past the lags' transients
        uni.step(turn)
        lag.step(turn)

    def slip(sim: Sim2D) -> np.ndarray:  # course minus heading (after the step's yaw update)
        course = np.arctan2(sim.vxy[0, :, 1], sim.vxy[0, :, 0])
        return np.angle(np.exp(1j * (course - sim.yaw[0])))

    # the unicycle moves along the heading it had at the step's start: one step's yaw advance behind
    np.testing.assert_allclose(slip(uni), -uni.vel[0, :, 1] * uni.config.dt, atol=1e-9)
    assert np.all(slip(lag) < slip(uni) - 0.2)  # the course lags a left turn's heading
    # the observed forward speed is the world velocity along the heading, short of the command
    fwd = np.cos(lag.yaw[0]) * lag.vxy[0, :, 0] + np.sin(lag.yaw[0]) * lag.vxy[0, :, 1]
    np.testing.assert_allclose(lag.vel[0, :, 0], fwd, atol=1e-12)
    assert np.all(lag.vel[0, :, 0] < uni.vel[0, :, 0])


def test_world_lag_predicts_the_bench_path_better_than_the_unicycle() -> None:
    turn = load_experiment("transfer_lag/turn.py")
    cmds = turn.commands(seed=0, seconds=8.0)
    b = turn.fly_bench(cmds)
    cfg = Sim2DConfig()
    a_v, a_w = 1 - math.exp(-turn.DT / cfg.tau_v), 1 - math.exp(-turn.DT / cfg.tau_w)
    err = {}
    for m in ("unicycle", "world_lag"):
        e = []
        for k in range(0, len(cmds) - 20, 5):
            p = turn.predict(m, cmds[k:k + 20], b["xy"][k], float(b["yaw"][k]), b["v"][k], float(b["w"][k]),
                             a_v, a_w)
            e.append(float(np.hypot(*(p[-1] - b["xy"][k + 20]))))
        err[m] = float(np.median(e))
    assert err["world_lag"] < 0.5 * err["unicycle"], err


def test_unknown_motion_model_is_refused_by_name() -> None:
    with pytest.raises(UserInputError, match="motion model 'skid'"):
        Sim2D(Sim2DConfig(scene="stage1", n_envs=1, motion="skid"))


def test_resume_with_another_motion_model_trains_the_rest_as_a_new_stage(tmp_path: Path) -> None:
    from cacda_bench.policies.learned import load_policy

    out = tmp_path / "run"
    cfg = dataclasses.replace(_cfg("cacda-drl", budget=800), eval_every=1, max_steps=40)
    Trainer(cfg, out).run()
    first = Trainer(cfg, out)
    first.load(out / CHECKPOINT)
    done = first.samples
    lag_cfg = configured(cfg, budget=1600, motion="world_lag")
    with pytest.raises(UserInputError, match=r"--budget above the \d+ samples it has"):
        Trainer(dataclasses.replace(lag_cfg, budget=done), out).load(out / CHECKPOINT)
    t = Trainer(lag_cfg, out)
    t.load(out / CHECKPOINT)
    assert [(s.name, s.motion, s.budget) for s in t.stages] == [
        ("stage2", "unicycle", done), ("stage2_world_lag", "world_lag", 1600 - done)]
    current = {k: v.clone() for k, v in t.model.actor.state_dict().items()}
    t._next_stage()  # what run() does at the stage's end: the current actor goes on, not the best
    assert all(torch.equal(current[k], v) for k, v in t.model.actor.state_dict().items())
    assert t.sim.config.motion == "world_lag" and t.best is None
    t = Trainer(lag_cfg, out)
    t.load(out / CHECKPOINT)
    t.run()
    rows = [json.loads(r) for r in (out / "metrics.jsonl").read_text().splitlines()]
    assert {r["stage"] for r in rows if r["samples_total"] > done} == {"stage2_world_lag"}
    ck, _ = load_policy(out / "policy.pt", "cacda-drl")
    assert (ck["stage"], ck["motion"]) == ("stage2_world_lag", "world_lag")
    assert read_checkpoint(out / "policy_stage2.pt")["motion"] == "unicycle"
    stages = json.loads((out / "config.json").read_text())["stages"]
    assert [s["motion"] for s in stages] == ["unicycle", "world_lag"]


def test_a_new_run_refuses_a_folder_with_another_runs_files_and_says_how_its_budget_rounds(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from cacda_bench.train.__main__ import main

    other = tmp_path / "drl"
    other.mkdir()
    (other / "config.json").write_text(json.dumps({"method": "cacda-drl"}))
    (other / "policy.pt").write_bytes(b"a DRL actor")
    args = ["--t-max", "400", "--envs", "2", "--quiet", "--precision", "fp32"]
    assert main(["cacda-crl", "--budget", "800", "--out", str(other), *args]) == 2
    err = capsys.readouterr().err
    assert f"{other}: holds another run's files (method cacda-drl): config.json, policy.pt" in err
    assert (other / "policy.pt").read_bytes() == b"a DRL actor"  # nothing changed
    assert main(["ppo-nc", "--budget", "500", "--out", str(tmp_path / "new"), "--stop-at-iteration", "1",
                 *args]) == 0
    assert "--budget 500 ends after 2 iteration(s), at least 800 samples" in capsys.readouterr().err


@pytest.mark.parametrize(("args", "message"), [
    (["--budget", "0"], "--budget must be > 0 samples, got 0"),
    (["--seed", "-1"], "--seed -1: expected an integer >= 0"),
    (["--envs", "0"], "--envs 0: expected an integer >= 1"),
    (["--threads", "0"], "--threads 0: expected an integer >= 1"),
    (["--ray-workers", "0"], "--ray-workers 0: expected an integer >= 1"),
    (["--eval-every", "-1"], "--eval-every -1: expected an integer >= 0"),
    (["--checkpoint-every-iter", "-2"], "--checkpoint-every-iter -2: expected an integer >= 0"),
    (["--checkpoint-minutes", "0"], "--checkpoint-minutes 0.0: expected minutes > 0"),
    (["--address", "10.0.0.1:6379"],
     "--address 10.0.0.1:6379: a Ray cluster's address, for --backend ray only"),
])
def test_bad_counts_are_refused_by_name_before_anything_is_written(
        args: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from cacda_bench.train.__main__ import main as train_main

    out = tmp_path / "run"
    assert train_main(["ppo-nc", "--out", str(out), *args]) == 2
    assert message in capsys.readouterr().err
    assert not out.exists()


def test_an_out_folder_that_cannot_be_made_and_a_resume_of_nothing_are_refused(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from cacda_bench.train.__main__ import main as train_main

    blocker = tmp_path / "file"
    blocker.write_text("")
    assert train_main(["ppo-nc", "--out", str(blocker / "run")]) == 2
    assert f"--out {blocker / 'run'}: cannot create the run's folder" in capsys.readouterr().err
    missing = tmp_path / "none"
    assert train_main(["ppo-nc", "--out", str(missing), "--resume"]) == 2
    assert f"{missing / 'checkpoint.pt'}: no checkpoint to resume from" in capsys.readouterr().err
    assert not missing.exists()  # a refused resume makes no folder
