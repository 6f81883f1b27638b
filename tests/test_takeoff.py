"""The take-off path as PX4 v1.14 flies it, in process: a vehicle on the ground, OFFBOARD then arm with a
climb setpoint streaming (MAVROS's order). The hover-thrust estimate's first valid value reaches
position control through PositionControl::updateHoverThrust, whose integrator bump keeps the thrust
continuous (MulticopterPositionControl calls it on every valid estimate, the first included)."""

from __future__ import annotations

import numpy as np

from cacda_bench.offboard.mavros import body_velocity_setpoint
from cacda_bench.px4 import layout
from cacda_bench.px4.commander import Commander
from cacda_bench.px4.hover_thrust import H_VALID
from cacda_bench.sim.world import Sim

TICK = 0.02


def _climb(up_until: float, end: float) -> dict[str, np.ndarray]:
    """Climb at 1 m/s (FLU vz = +1) until `up_until`, then vz = 0, to `end`; the record at TICK."""
    sim = Sim("hover", on_ground=True)
    cmd = Commander(sim)
    steps = round(TICK / sim.timing.physics_dt)
    rows = []
    k = 0
    while sim.time < end:
        vz = 1.0 if sim.time < up_until else 0.0
        sim.send(0, body_velocity_setpoint(0.0, 0.0, vz, 0.0, target_system=1))
        if k == 5:
            assert cmd.set_mode(0, "OFFBOARD") and cmd.arm(0)
        cmd.tick(TICK)
        sim.advance(steps)
        x = sim.X[0]
        rows.append((sim.time, -x[layout.X_NED_VEL + 2], -x[layout.X_NED_POS + 2],
                     -x[layout.X_POS_OUT + 15], x[layout.X_HTE + H_VALID]))
        k += 1
    a = np.array(rows)
    return {"t": a[:, 0], "climb": a[:, 1], "up": a[:, 2], "thrust": a[:, 3], "valid": a[:, 4]}


def test_a_climb_from_the_ground_neither_saturates_nor_overshoots() -> None:
    r = _climb(8.0, 12.0)
    assert r["valid"][-1] > 0.5 and r["valid"][0] < 0.5  # the estimate became valid in the climb
    assert r["up"][-1] > 1.5  # it took off
    assert r["thrust"].max() < 0.95  # no saturation at the handoff
    assert r["climb"].max() <= 1.1  # overshoot within 10 % of the 1 m/s setpoint
    at = int(np.searchsorted(r["t"], 8.0))
    assert r["up"][at:].max() - r["up"][at] <= 0.3  # no climb past vz = 0 beyond 0.3 m


def test_the_thrust_is_continuous_when_the_estimate_becomes_valid() -> None:
    r = _climb(8.0, 8.0)
    k = int(np.argmax(r["valid"] > 0.5))
    assert k > 0
    window = r["thrust"][k - 1:k + 25]  # the half second after the estimate's first valid value
    assert np.abs(window - r["thrust"][k - 1]).max() < 0.05  # the bump absorbs the 0.5 -> ~0.7 change
