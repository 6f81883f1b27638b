"""`python -m cacda_bench.demo`: fly a box under body-velocity setpoints and print what it measured.

The offboard path is the paper's: MAVROS-style body-frame velocity setpoints (vx, vy = 0,
vz from the height PID on an altitude read with §4.1's N(0, 0.1 m) noise, yaw rate) into the
emulated PX4 cascade. The box: four 5 m legs at 1 m/s, each followed by a 90° left turn at
0.5 rad/s.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np

from cacda_bench.errors import SimulationUnstable, UserInputError
from cacda_bench.offboard.height_pid import HeightPid
from cacda_bench.offboard.mavros import body_velocity_setpoint
from cacda_bench.sim.world import Sim

TRANSIENT_S = 1.5  # the speed and yaw-rate errors are measured after this much of each leg and turn


def check_leg(leg_m: float, speed: float, flags: bool = False) -> None:
    """A leg long enough to measure its speed after the transient, named as the CLI's flags (`flags`) or
    in the library's words."""
    if not leg_m / speed > TRANSIENT_S:
        what = f"--leg {leg_m:g} at --speed {speed:g}" if flags else f"a {leg_m:g} m leg at {speed:g} m/s"
        leg = "--leg" if flags else "leg"
        raise UserInputError(f"{what} lasts {leg_m / speed:g} s, not longer than the {TRANSIENT_S:g} s "
                             f"transient after which the speed is measured: give a {leg} over "
                             f"{TRANSIENT_S * speed:g} m")


def box_profile(leg_m: float, speed: float, turn_rate: float) -> list[tuple[float, float, float]]:
    """[(duration s, vx m/s, wz rad/s)] for a counter-clockwise box."""
    segs = []
    for _ in range(4):
        segs.append((leg_m / speed, speed, 0.0))
        segs.append(((math.pi / 2) / turn_rate, 0.0, turn_rate))
    return segs


def run_box(scene: str = "hover", vehicle: str | None = None, leg_m: float = 5.0,
            speed: float = 1.0, turn_rate: float = 0.5, noise_std: float = 0.1,
            seed: int = 0) -> dict[str, float]:
    check_leg(leg_m, speed)
    sim = Sim(scene, vehicle=vehicle)
    rng = np.random.default_rng(seed)
    pid = HeightPid()
    dt_off = sim.timing.offboard_steps * sim.timing.physics_dt
    alt_sp = sim.scene.altitude
    corners = [sim.positions()[0].copy()]
    alt_err, speed_err, rate_err = [], [], []
    wall = time.perf_counter()
    for duration, vx, wz in box_profile(leg_m, speed, turn_rate):
        for k in range(round(duration / dt_off)):
            z = sim.positions()[0, 2] + rng.normal(0.0, noise_std)
            vz = pid.update(alt_sp, z, dt_off)
            sim.send(0, body_velocity_setpoint(vx, 0.0, vz, wz, target_system=1))
            sim.advance(sim.timing.offboard_steps)
            alt_err.append(sim.positions()[0, 2] - alt_sp)
            if k * dt_off > TRANSIENT_S:
                if vx > 0:
                    speed_err.append(float(np.linalg.norm(sim.velocities()[0, :2])) - vx)
                else:
                    rate_err.append(float(sim.body_rates()[0, 2]) - wz)
        if vx == 0.0:
            corners.append(sim.positions()[0].copy())
    wall = time.perf_counter() - wall
    closure = float(np.linalg.norm(corners[-1][:2] - corners[0][:2]))
    return {
        "sim_time_s": sim.time,
        "wall_time_s": wall,
        "real_time_factor": sim.time / wall,
        "altitude_max_abs_err_m": float(np.max(np.abs(alt_err))),
        "speed_median_err_m_s": float(np.median(speed_err)),
        "yaw_rate_median_err_rad_s": float(np.median(rate_err)),
        "box_closure_err_m": closure,
        "offboard_rejected": float(sum(sim.receivers[0].rejected.values())),
        "events": float(len(sim.events)),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m cacda_bench.demo", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scene", default="hover")
    ap.add_argument("--vehicle", default=None, help="asset name (default: the scene's)")
    ap.add_argument("--leg", type=float, default=5.0, help="box leg, m")
    ap.add_argument("--speed", type=float, default=1.0, help="m/s, in (0, 1] as the paper's vx")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    if not 0.0 < args.speed <= 1.0:
        print(f"error: --speed {args.speed} must lie in (0, 1] m/s (paper eq. 6)", file=sys.stderr)
        return 2
    if not args.leg > 0.0:
        print(f"error: --leg {args.leg} must be > 0 m", file=sys.stderr)
        return 2
    try:
        check_leg(args.leg, args.speed, flags=True)
        r = run_box(args.scene, args.vehicle, args.leg, args.speed, seed=args.seed)
    except UserInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except SimulationUnstable as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    from rich.console import Console
    from rich.table import Table

    t = Table(title=f"box flight: {args.leg:g} m legs at {args.speed:g} m/s, PX4 v1.14 cascade")
    t.add_column("measured")
    t.add_column("value", justify="right")
    for k, v in r.items():
        t.add_row(k, f"{v:.4g}")
    Console().print(t)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
