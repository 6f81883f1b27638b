"""What a planar LiDAR ring sees of the other UAVs in flight: the bench's altitude and tilt statistics.

    python experiments/transfer_lag/visibility.py [--runs 4] [--seconds 30]
        -> cacda_bench/train/measured/visibility.json (read by train/sim2d.py, visibility="ring")

On the bench each UAV's ring is a plane through its LiDAR mount (0.03 m above the iris's centre),
tilted with the body, and another UAV is hit only where that plane cuts its hull (±0.055 m around
its centre; experiments/transfer_gap/lidar_in_flight.md: 36-38 % of the trainer's UAV beams are
missed in flight). Two things decide the cut, both measured here on one UAV flying the bench's full
offboard path (MAVROS setpoint, the height PID on §4.1's altitude read with N(0, 0.1 m) noise at the
offboard rate, PX4's cascade, the iris plant) under the seeded, policy-like commands of turn.py:

- the altitude error z - z_ref at the policy instants: its std and its autocorrelation, fitted as
  an AR(2) process at the 0.1 s policy period whose autocorrelation is closest (least squares over
  lags 1-20, a grid over the stationary region) to the measured one; the height loop's response is
  smooth, so an AR(1)/Ornstein-Uhlenbeck fit of the lag-1 value overstates the correlation at 1-2 s
  (both are reported beside the measured autocorrelation);
- the tilt: the horizontal part of the body's z axis against the world-frame acceleration and
  velocity over the last policy period, fitted as n_xy = alpha a / g + beta v / g (least squares,
  isotropic), with the residual's std per axis. A small-angle multicopter tilts by a / g to
  accelerate; beta is what the plant's drag adds in steady flight.

The 2-D trainer (Sim2DConfig(visibility="ring")) draws each UAV's altitude error from that AR(2)
process, tilts each ring by the fitted model from its own 2-D velocity and acceleration (plus the
residual as white noise), and drops a beam's hit on another UAV where the tilted plane passes
above or below that UAV's hull.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from turn import DT, SETTLE, commands

from cacda_bench.model.builder import uav_prefix
from cacda_bench.offboard.height_pid import HeightPid
from cacda_bench.offboard.mavros import body_velocity_setpoint
from cacda_bench.sim.bench import BenchConfig
from cacda_bench.sim.world import Sim

HERE = Path(__file__).resolve().parent
G = 9.80665
LAGS = (1, 2, 5, 10, 20)  # policy periods
FIT_LAGS = 20


def ar2_acf(phi1: float | np.ndarray, phi2: float | np.ndarray, lags: int) -> np.ndarray:
    """Autocorrelation of a stationary AR(2) at lags 0..lags (Yule-Walker recursion)."""
    r = [np.ones_like(np.asarray(phi1, dtype=float)), np.asarray(phi1 / (1 - phi2), dtype=float)]
    for _ in range(2, lags + 1):
        r.append(phi1 * r[-1] + phi2 * r[-2])
    return np.array(r)


def fit_ar2(measured: np.ndarray) -> tuple[float, float]:
    """(phi1, phi2) of the stationary AR(2) whose autocorrelation at lags 1..len is closest."""
    p1, p2 = np.meshgrid(np.linspace(0.0, 2.0, 801), np.linspace(-0.999, 0.0, 400))
    ok = (p1 + p2 < 0.999) & (p2 - p1 < 0.999)
    r = ar2_acf(p1, p2, len(measured))[1:]
    err = np.where(ok, np.sum((r - measured[:, None, None]) ** 2, axis=0), np.inf)
    i = np.unravel_index(np.argmin(err), err.shape)
    return float(p1[i]), float(p2[i])


def body_z(sim: Sim) -> np.ndarray:
    w, x, y, z = sim.data.qpos[sim._quat_idx][0]
    return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


def fly(cmds: np.ndarray, seed: int) -> dict[str, np.ndarray]:
    """At every policy instant: the altitude error, the body z axis, the world velocity (horizontal)."""
    sim = Sim("hover")
    pid = HeightPid()
    sigma = BenchConfig().height_noise_std
    rng = np.random.default_rng(1000 + seed)
    off = sim.timing.offboard_steps
    dt_off = off * sim.timing.physics_dt
    per_policy = round(DT / dt_off)

    def hold(cmd: np.ndarray, n_off: int) -> None:
        for _ in range(n_off):
            z = sim.positions()[0, 2] + rng.normal(0.0, sigma)
            vz = pid.update(sim.scene.altitude, z, dt_off)
            sim.send(0, body_velocity_setpoint(cmd[0], 0.0, vz, cmd[1], target_system=1))
            sim.advance(off)

    hold(np.zeros(2), round(SETTLE / dt_off))
    rows = []
    for k in range(len(cmds) + 1):
        rows.append((sim.positions()[0, 2] - sim.scene.altitude, *body_z(sim), *sim.velocities()[0, :2]))
        if k < len(cmds):
            hold(cmds[k], per_policy)
    a = np.array(rows)
    return {"dz": a[:, 0], "nz": a[:, 1:4], "v": a[:, 4:6]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=4)
    ap.add_argument("--seconds", type=float, default=30.0)
    args = ap.parse_args(argv)
    if args.runs < 1 or args.seconds < 5.0:
        ap.error("--runs must be >= 1 and --seconds >= 5")
    dz, n_xy, acc, vel = [], [], [], []
    for seed in range(args.runs):
        b = fly(commands(seed, args.seconds), seed)
        dz.append(b["dz"])
        a = np.diff(b["v"], axis=0) / DT  # over the last policy period, as the trainer has it
        acc.append(a)
        vel.append(b["v"][1:])
        n_xy.append(b["nz"][1:, :2] / b["nz"][1:, 2:3])  # the plane's slope: dz = -n_xy . r
    z = np.concatenate(dz)
    A, V, N = np.concatenate(acc), np.concatenate(vel), np.concatenate(n_xy)
    # isotropic fit: both axes share alpha, beta
    X = np.stack([np.concatenate([A[:, 0], A[:, 1]]), np.concatenate([V[:, 0], V[:, 1]])], axis=1) / G
    y = np.concatenate([N[:, 0], N[:, 1]])
    coef, *_ = np.linalg.lstsq(X, y, rcond=None)
    resid = y - X @ coef
    # autocorrelation pooled over the runs (each run about its own mean)
    x = [d - d.mean() for d in dz]
    g0 = sum(float(np.dot(d, d)) for d in x) / sum(len(d) for d in x)

    def acf(k: int) -> float:
        return sum(float(np.dot(d[k:], d[:-k])) for d in x) / sum(len(d) - k for d in x) / g0

    measured = np.array([acf(k) for k in range(1, FIT_LAGS + 1)])
    phi1, phi2 = fit_ar2(measured)
    ar2 = ar2_acf(phi1, phi2, max(LAGS))
    r1 = acf(1)
    sim = Sim("hover")
    hull = sim.model.geom(f"{uav_prefix(0)}hull")
    ring_dz = float(sim.vehicle.spec().site("lidar_mount").pos[2])
    out = {
        "command": "python experiments/transfer_lag/visibility.py " + " ".join(
            argv if argv is not None else sys.argv[1:]),
        "runs": args.runs, "seconds": args.seconds, "policy_dt_s": DT,
        "ring_height_above_centre_m": ring_dz,
        "hull_half_height_m": float(hull.size[2]),
        "altitude": {
            "std_m": float(np.std(z)),
            "mean_m": float(np.mean(z)),
            "ar2": {"phi1": phi1, "phi2": phi2,
                    "innovation_std_m": math.sqrt(g0 * (1 - phi1 * ar2[1] - phi2 * ar2[2]))},
            "autocorrelation": {str(k): {"measured": acf(k), "ar2": ar2[k], "ar1_from_lag1": r1 ** k}
                                for k in LAGS},
        },
        "tilt": {
            "alpha_accel": float(coef[0]),
            "beta_velocity": float(coef[1]),
            "residual_std": float(np.std(resid)),
            "r2": float(1 - np.var(resid) / np.var(y)),
            "tilt_median_deg": float(np.degrees(np.median(np.arctan(np.hypot(N[:, 0], N[:, 1]))))),
            "tilt_p90_deg": float(np.degrees(np.percentile(np.arctan(np.hypot(N[:, 0], N[:, 1])), 90))),
        },
    }
    dest = HERE.parents[1] / "cacda_bench" / "train" / "measured" / "visibility.json"
    dest.write_text(json.dumps(out, indent=2) + "\n")
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
