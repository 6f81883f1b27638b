"""experiments/train/grad_noise.py: a batch's policy gradient is the one the update's first step
follows (line 12 of Algorithm 1 at θ = θ_old, where ρ = 1 and its KL terms have no gradient); a run's
frozen actor gives one such gradient per batch, and the cosines of equal batches are 1; a folder without
a checkpoint is refused by name, exit 2."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import torch

from cacda_bench.train.ppo import kl_penalty_loss
from cacda_bench.train.trainer import Trainer
from tests.tiny import load_experiment, tiny_config


def _script() -> Any:
    return load_experiment("train/grad_noise.py")


def test_a_batch_gradient_is_the_updates_first_direction(tmp_path: Path) -> None:
    gn = _script()
    t = Trainer(tiny_config(), tmp_path / "run")
    batch, _ = t.rollout()
    g = gn.batch_gradient(t.model, batch)
    # the update's loss at the start (ratio 1, KL 0), with Algorithm 1's beta and xi terms
    params = list(t.model.actor.parameters())
    adv = (batch.adv - batch.adv.mean()) / (batch.adv.std() + 1e-8)
    with torch.no_grad():
        mean_old = t.model.mean(*batch.take(torch.arange(len(batch))))
    mean = t.model.mean(*batch.take(torch.arange(len(batch))))
    ratio = torch.exp(t.model.log_prob(mean, batch.action) - t.model.log_prob(mean_old, batch.action))
    loss = kl_penalty_loss(ratio, adv, t.model.kl(mean_old, mean).mean(), 3.0, 50.0, 15e-4)
    expected = -torch.cat([p.flatten() for p in torch.autograd.grad(loss, params)]).double().numpy()
    np.testing.assert_allclose(g, expected, rtol=1e-4, atol=1e-7 * np.abs(expected).max())
    assert np.linalg.norm(g) > 0
    assert gn.cosines([g, 2.0 * g, -g]) == pytest.approx([1.0, -1.0, -1.0])


def test_a_runs_frozen_actor_gives_a_gradient_per_batch(tmp_path: Path) -> None:
    gn = _script()
    run = tmp_path / "run"
    Trainer(tiny_config(), run).run()
    before = (run / "checkpoint.pt").read_bytes()
    argv = [str(run), "--name", "tiny", "--batches", "4", "--group", "2", "--out", str(tmp_path), "--",
            "ppo-nc", "--envs", "2", "--t-max", "400"]
    assert gn.main(argv) == 0
    r = json.loads((tmp_path / "grad_noise_tiny.json").read_text())
    assert (r["single"]["pairs"], r["grouped"]["pairs"]) == (6, 1)
    assert all(-1.0 <= c <= 1.0 for c in r["single"]["cos"])
    assert (r["t_max"], r["sigma"], r["stage_sigma"]) == (400, 0.3, 0.3)
    assert (run / "checkpoint.pt").read_bytes() == before  # the run is not touched
    # twice the exploration noise: every term of ∇log π = (a − μ)/σ² ∇μ = ε/σ ∇μ halves in scale
    wide_argv = [str(run), "--name", "wide0.6", "--batches", "4", "--group", "2", "--sigma", "0.6",
                 "--out", str(tmp_path), "--", "ppo-nc", "--envs", "2", "--t-max", "400"]
    assert gn.main(wide_argv) == 0
    wide = json.loads((tmp_path / "grad_noise_wide0.6.json").read_text())
    assert (wide["sigma"], wide["stage_sigma"]) == (0.6, 0.3)
    assert wide["grad_norm_median"] < r["grad_norm_median"]
    # another GAE lambda scores the same batches (the run's generators restored) with other advantages
    lams = {}
    for lam in ("0.95", "0.5"):
        assert gn.main([str(run), "--name", f"lam{lam}", "--batches", "4", "--group", "2", "--lam", lam,
                        "--out", str(tmp_path), "--", "ppo-nc", "--envs", "2", "--t-max", "400"]) == 0
        lams[lam] = json.loads((tmp_path / f"grad_noise_lam{lam}.json").read_text())
    assert (r["lam"], lams["0.95"]["lam"], lams["0.5"]["lam"]) == (0.95, 0.95, 0.5)
    assert lams["0.95"]["gram"] == r["gram"]  # the run's own lambda: the same measurement
    assert lams["0.5"]["gram"] != r["gram"]


def test_a_folder_without_a_checkpoint_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert _script().main([str(tmp_path), "--name", "x", "--", "ppo-nc"]) == 2
    assert f"{tmp_path}: no checkpoint.pt" in capsys.readouterr().err


def test_signal_and_noise_separate_a_common_gradient_from_independent_noise() -> None:
    gn = _script()
    m, c = 6, 0.7
    g = np.zeros(m + 1)
    g[0] = 2.0
    noisy = [g + np.sqrt(c) * np.eye(m + 1)[i + 1] for i in range(m)]  # noise orthogonal to g and each other
    gram = np.array([[a @ b for b in noisy] for a in noisy])
    assert gn.signal_noise(gram) == pytest.approx((4.0, c))
    same = np.array([[g @ g] * m] * m)
    assert gn.signal_noise(same) == pytest.approx((4.0, 0.0))
