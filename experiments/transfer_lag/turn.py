"""How well the 2-D trainer's motion model predicts the bench's path under policy-like commands.

    python experiments/transfer_lag/turn.py [--runs 5] [--seconds 20]
        -> experiments/transfer_lag/turn.json, turn.md

The trainer (cacda_bench.train.sim2d) moves a UAV as a unicycle: the speed and the yaw rate
follow the commanded [vx, wz] through first-order lags (lag.json), and the UAV always moves along
its heading. A multicopter under PX4's velocity loop does not: [vx, 0] is a setpoint in the body
frame, rotated into the world by the current yaw, and the *world-frame* velocity follows it with
the velocity loop's lag, so in a turn the course lags the heading (the vehicle slides outward).

Each run sends the same seeded, piecewise-constant command sequence (vx in [0.2, 1] m/s, wz in
[-1, 1] rad/s, each held 0.3-2 s, changed at the 10 Hz policy instants) through the bench's full
offboard path (MAVROS setpoint, height PID, PX4 cascade, iris plant) and through two 2-D models
started from the same state: `unicycle` (the trainer's, step for step as sim2d._step) and
`world_lag` (the world-frame velocity lags the rotated setpoint with the same τ_v; the yaw rate as
in the trainer). Reported: the position error against the bench after 1, 2 and 5 s of open-loop
prediction from every policy instant (what matters to a policy that decides every 0.1 s is a
horizon of a few seconds), and the bench's slip angle (course minus heading) in turns.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from cacda_bench.offboard.height_pid import HeightPid
from cacda_bench.offboard.mavros import body_velocity_setpoint
from cacda_bench.sim.world import Sim
from cacda_bench.train.sim2d import Sim2DConfig

HERE = Path(__file__).resolve().parent
DT = 0.1  # s, policy period
SETTLE = 1.0  # s of hover before the first command
HORIZONS = (1.0, 2.0, 5.0)  # s


def commands(seed: int, seconds: float) -> np.ndarray:
    """(K, 2) [vx, wz] per policy step, piecewise constant."""
    rng = np.random.default_rng(seed)
    out: list[np.ndarray] = []
    k = round(seconds / DT)
    while len(out) < k:
        hold = int(rng.integers(3, 21))
        cmd = np.array([rng.uniform(0.2, 1.0), rng.uniform(-1.0, 1.0)])
        out.extend([cmd] * hold)
    return np.array(out[:k])


def fly_bench(cmds: np.ndarray) -> dict[str, np.ndarray]:
    """States at every policy instant: xy (K+1, 2), yaw, world velocity (K+1, 2), yaw rate."""
    sim = Sim("hover")
    pid = HeightPid()
    off = sim.timing.offboard_steps
    dt_off = off * sim.timing.physics_dt
    per_policy = round(DT / dt_off)

    def hold(cmd: np.ndarray, n_off: int) -> None:
        for _ in range(n_off):
            vz = pid.update(sim.scene.altitude, sim.positions()[0, 2], dt_off)
            sim.send(0, body_velocity_setpoint(cmd[0], 0.0, vz, cmd[1], target_system=1))
            sim.advance(off)

    hold(np.zeros(2), round(SETTLE / dt_off))
    rows = []
    for k in range(len(cmds) + 1):
        rows.append((*sim.positions()[0, :2], sim.yaws()[0], *sim.velocities()[0, :2],
                     sim.body_rates()[0, 2]))
        if k < len(cmds):
            hold(cmds[k], per_policy)
    a = np.array(rows)
    return {"xy": a[:, 0:2], "yaw": a[:, 2], "v": a[:, 3:5], "w": a[:, 5]}


def predict(model: str, cmds: np.ndarray, xy: np.ndarray, yaw: float, v_world: np.ndarray, w: float,
            a_v: float, a_w: float) -> np.ndarray:
    """Open-loop 2-D prediction of the positions after each of cmds, from one bench state."""
    x, y, th = float(xy[0]), float(xy[1]), yaw
    speed = math.cos(th) * v_world[0] + math.sin(th) * v_world[1]  # the trainer's state: forward speed
    vx, vy = float(v_world[0]), float(v_world[1])
    out = np.empty((len(cmds), 2))
    for k, (v_cmd, w_cmd) in enumerate(cmds):
        w += a_w * (w_cmd - w)
        if model == "unicycle":  # sim2d._step, line for line
            speed += a_v * (v_cmd - speed)
            x += speed * math.cos(th) * DT
            y += speed * math.sin(th) * DT
        else:  # world_lag: the world-frame velocity lags the body setpoint rotated by the yaw
            vx += a_v * (v_cmd * math.cos(th) - vx)
            vy += a_v * (v_cmd * math.sin(th) - vy)
            x += vx * DT
            y += vy * DT
        th = math.atan2(math.sin(th + w * DT), math.cos(th + w * DT))
        out[k] = x, y
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=20.0)
    args = ap.parse_args(argv)
    if args.runs < 1 or args.seconds < max(HORIZONS) + DT:
        ap.error(f"--runs must be >= 1 and --seconds > {max(HORIZONS)}")
    cfg = Sim2DConfig()
    a_v, a_w = 1.0 - math.exp(-DT / cfg.tau_v), 1.0 - math.exp(-DT / cfg.tau_w)
    errors: dict[str, dict[float, list[float]]] = {m: {h: [] for h in HORIZONS}
                                                   for m in ("unicycle", "world_lag")}
    slip: list[float] = []
    for seed in range(args.runs):
        cmds = commands(seed, args.seconds)
        b = fly_bench(cmds)
        for k in range(len(cmds)):
            for m in errors:
                steps = round(max(HORIZONS) / DT)
                if k + steps > len(cmds):
                    continue
                p = predict(m, cmds[k:k + steps], b["xy"][k], float(b["yaw"][k]), b["v"][k], float(b["w"][k]),
                            a_v, a_w)
                for h in HORIZONS:
                    j = round(h / DT)
                    errors[m][h].append(float(np.hypot(*(p[j - 1] - b["xy"][k + j]))))
        speed = np.hypot(b["v"][:, 0], b["v"][:, 1])
        turning = (speed > 0.3) & (np.abs(b["w"]) > 0.3)
        course = np.arctan2(b["v"][:, 1], b["v"][:, 0])
        d = np.angle(np.exp(1j * (course - b["yaw"])))
        slip.extend(np.degrees(np.abs(d[turning])).tolist())
    res = {
        "command": "python experiments/transfer_lag/turn.py "
                   + " ".join(argv if argv is not None else sys.argv[1:]),
        "tau_v_s": cfg.tau_v, "tau_w_s": cfg.tau_w, "runs": args.runs, "seconds": args.seconds,
        "position_error_m": {m: {f"{h:g}s": {"median": float(np.median(e[h])),
                                              "p90": float(np.percentile(e[h], 90))}
                                 for h in HORIZONS} for m, e in errors.items()},
        "slip_deg_in_turns": {"median": float(np.median(slip)), "p90": float(np.percentile(slip, 90))},
    }
    (HERE / "turn.json").write_text(json.dumps(res, indent=2) + "\n")
    lines = ["# The trainer's motion model against the bench", "", f"`{res['command'].strip()}`: "
             f"{args.runs} seeded command sequences of {args.seconds:g} s; open-loop prediction from every "
             "policy instant (see the script's docstring). Position error against the bench, m.", "",
             "| model | " + " | ".join(f"{h:g} s median / p90" for h in HORIZONS) + " |",
             "|---|" + "---|" * len(HORIZONS)]
    for m, e in res["position_error_m"].items():
        lines.append(f"| `{m}` | " + " | ".join(f"{e[f'{h:g}s']['median']:.2f} / {e[f'{h:g}s']['p90']:.2f}"
                                              for h in HORIZONS) + " |")
    s = res["slip_deg_in_turns"]
    lines += ["", f"Bench slip angle (course − heading) while turning (|wz| > 0.3 rad/s, speed > 0.3 m/s): "
              f"median {s['median']:.0f}°, p90 {s['p90']:.0f}° (the unicycle's is 0)."]
    (HERE / "turn.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
