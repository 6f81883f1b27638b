"""The land detector as PX4 v1.14's MulticopterLandDetector runs it (px4/commander.py), in process: never
"landed" while hovering or climbing, after a landing its three stages (ground contact, maybe landed,
landed) pass in order, landed comes after touchdown within LNDMC_TRIG_TIME plus the thrust's wind-down,
and COM_DISARM_LAND later the vehicle disarms."""

from __future__ import annotations

from cacda_bench.offboard.mavros import body_velocity_setpoint
from cacda_bench.px4.commander import COM_DISARM_LAND, Commander
from cacda_bench.sim.world import Sim

TICK = 0.02


def test_landing_passes_the_three_stages_in_order_then_disarms() -> None:
    sim = Sim("hover", on_ground=True)
    cmd = Commander(sim)
    steps = round(TICK / sim.timing.physics_dt)
    rows, k = [], 0
    ground = float(sim.positions()[0, 2])
    while sim.time < 40.0 and (k < 50 or cmd.v[0].armed):
        t = sim.time
        if t < 14.0:  # take off and climb to ~2.8 m by 8 s, then hover
            sim.send(0, body_velocity_setpoint(0.0, 0.0, 1.0 if t < 8.0 else 0.0, 0.0, target_system=1))
        if k == 5:
            assert cmd.set_mode(0, "OFFBOARD") and cmd.arm(0)
        if abs(t - 14.0) < TICK / 2:
            assert cmd.set_mode(0, "AUTO.LAND")
        cmd.tick(TICK)
        sim.advance(steps)
        v = cmd.v[0]
        rows.append((sim.time, float(sim.positions()[0, 2]) - ground, v.ground_contact, v.maybe_landed,
                     v.landed, v.armed))
        k += 1
    flying = [r for r in rows if 6.0 < r[0] < 14.0]  # lift-off comes after spool-up and the ramp (~4.7 s)
    assert min(r[1] for r in flying) > 0.5 and max(r[1] for r in flying) > 2.0  # it flew
    assert not any(r[2] or r[3] or r[4] for r in flying)  # no stage while climbing or hovering
    def first(col: int) -> float:
        return next(r[0] for r in rows if r[0] > 14.0 and r[col])

    touchdown = next(r[0] for r in rows if r[0] > 14.0 and r[1] < 0.02)
    t_gc, t_ml, t_ld = first(2), first(3), first(4)
    assert touchdown <= t_gc <= t_ml <= t_ld  # the stages in order, none before touchdown
    # LNDMC_TRIG_TIME (1 s) plus the thrust winding down to maybe-landed's 10 % (the z integrator at
    # MPC_Z_VEL_I_ACC against the land speed): ~4 s here
    assert t_ld - touchdown <= 5.0
    t_disarm = next(r[0] for r in rows if r[0] > t_ld and not r[5])
    assert abs(t_disarm - t_ld - COM_DISARM_LAND) <= 2 * TICK
