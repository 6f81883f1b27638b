"""Measure the bench's response to the policy's setpoints, for the 2-D trainer's lag model.

    python experiments/transfer_lag/measure.py          # writes cacda_bench/train/measured/lag.json

Steps of the two action components through the full offboard path (MAVROS setpoint, height PID,
PX4 cascade, iris plant), from hover: vx 0 -> 1 m/s and wz 0 -> 0.5 rad/s, each from rest and
each alone (and the speed step once more with the iris's rotor drag off, to separate the
controller from the plant); the time constant is the time to 63.2 % of the final value
(first-order fit), and a dead time is the time to 5 %. The trainer's default lag reads this
file (cacda_bench.train.sim2d).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from cacda_bench.offboard.height_pid import HeightPid
from cacda_bench.offboard.mavros import body_velocity_setpoint
from cacda_bench.sim.world import Sim

OUT = Path(__file__).resolve().parents[2] / "cacda_bench" / "train" / "measured" / "lag.json"
STEP_AT = 1.0
DURATION = 8.0


def step_response(vx: float, wz: float, rotor_drag: bool = True) -> tuple[np.ndarray, np.ndarray]:
    sim = Sim("hover")
    if not rotor_drag:  # the controller alone: Gazebo's rotor drag switched off
        from cacda_bench.px4 import layout

        sim.C[layout.C_DRAG] = 0.0
    pid = HeightPid()
    off = sim.timing.offboard_steps
    dt = off * sim.timing.physics_dt
    rows = []
    for _ in range(round(DURATION / dt)):
        on = sim.time >= STEP_AT - 1e-9
        vz = pid.update(sim.scene.altitude, sim.positions()[0, 2], dt)
        sim.send(0, body_velocity_setpoint(vx if on else 0.0, 0.0, vz, wz if on else 0.0, target_system=1))
        for _ in range(off):
            sim.advance(1)
            yaw = sim.yaws()[0]
            v = sim.velocities()[0]
            rows.append((sim.time, np.cos(yaw) * v[0] + np.sin(yaw) * v[1], sim.body_rates()[0, 2]))
    a = np.array(rows)
    return a[:, 0] - STEP_AT, a[:, 1] if vx else a[:, 2]


def fit(t: np.ndarray, y: np.ndarray, target: float) -> dict[str, float]:
    after = t >= 0
    t, y = t[after], y[after] / target
    tau = float(t[np.argmax(y >= 1 - np.exp(-1))])
    dead = float(t[np.argmax(y >= 0.05)])
    t90 = float(t[np.argmax(y >= 0.9)])
    return {"tau_63_s": tau, "dead_5pct_s": dead, "t90_s": t90, "final_ratio": float(y[-1]),
            "overshoot": float(max(0.0, y.max() - 1.0))}


def main() -> None:
    res = {
        "forward_speed": fit(*step_response(1.0, 0.0), 1.0),
        "yaw_rate": fit(*step_response(0.0, 0.5), 0.5),
        "forward_speed_without_rotor_drag": fit(*step_response(1.0, 0.0, rotor_drag=False), 1.0),
        "command": "python experiments/transfer_lag/measure.py",
        "setup": "scene hover_v1 (iris), PX4 v1.14 defaults, height PID default gains, no noise",
    }
    OUT.write_text(json.dumps(res, indent=2) + "\n")
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
