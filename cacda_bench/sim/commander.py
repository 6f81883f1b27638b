"""PX4's commander, navigator and takeoff state machine, as far as an offboard client meets them.

Per vehicle: arming; the navigation state (Hold = AUTO.LOITER, Position (no sticks: holds),
OFFBOARD, AUTO.TAKEOFF, AUTO.LAND); mc_pos_control's takeoff state machine (Takeoff.cpp:
disarmed -> spool-up (COM_SPOOLUP_TIME) -> ready for takeoff -> ramp-up (the upward velocity limit
rises from −g/MPC_Z_VEL_P_ACC to the mode's climb limit over MPC_TKO_RAMP_T) -> flight; before
flight the minimum thrust is 0 and the tilt limit MPC_TILTMAX_LND; before ramp-up the thrust
setpoint is zero and the integrators are reset); a land detector; auto-disarm after landing
(COM_DISARM_LAND) and when no takeoff follows arming (COM_DISARM_PRFLT); the offboard-loss
failsafe (COM_OF_LOSS_T -> Hold).

Simplified, and stated: the land detector declares "landed" after 0.3 s of ground contact
with a vertical speed below 0.3 m/s (PX4 combines thrust, accelerations and velocities over
several stages); Hold brakes with a position step to the point of entry (PX4's navigator plans a
jerk-limited stop); AUTO.TAKEOFF climbs to MIS_TAKEOFF_ALT = 2.5 m above the arming point at
MPC_TKO_SPEED and then holds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from cacda_bench.model.builder import GRAVITY
from cacda_bench.px4 import layout
from cacda_bench.px4.mathlib import quat_yaw
from cacda_bench.sim.world import Event, Sim

MIS_TAKEOFF_ALT = 2.5  # m
COM_DISARM_LAND = 2.0  # s
LAND_CONTACT_TIME = 0.3  # s
NAV_STATES = ("AUTO.LOITER", "POSCTL", "OFFBOARD", "AUTO.TAKEOFF", "AUTO.LAND")
TKO_DISARMED, TKO_SPOOLUP, TKO_READY, TKO_RAMPUP, TKO_FLIGHT = range(5)


@dataclass
class VehicleState:
    armed: bool = False
    nav: str = "AUTO.LOITER"
    takeoff: int = TKO_DISARMED
    spool_t: float = 0.0
    ramp: float = 0.0
    landed: bool = True
    contact_t: float = 0.0
    landed_t: float = 0.0
    armed_t: float = 0.0
    has_flown: bool = False
    home: tuple[float, float, float] = (0.0, 0.0, 0.0)  # NED
    takeoff_z: float = 0.0  # NED target of AUTO.TAKEOFF
    failsafe: bool = False


class Commander:
    """Drives `Sim` vehicles through PX4's modes; call `tick(dt)` between `sim.advance` calls."""

    def __init__(self, sim: Sim):
        self.sim = sim
        self.v = [VehicleState() for _ in range(sim.n)]
        for i in range(sim.n):
            self.v[i].home = tuple(sim.X[i, layout.X_NED_POS:layout.X_NED_POS + 3])
            self.v[i].contact_t = LAND_CONTACT_TIME  # at rest on the ground since boot
            if not sim.on_ground:  # airborne reset: armed, flying, in OFFBOARD
                self.v[i] = VehicleState(armed=True, nav="OFFBOARD", takeoff=TKO_FLIGHT, landed=False,
                                         has_flown=True, home=self.v[i].home)

    @property
    def p(self) -> Any:
        """The parameters in force (Sim.set_params replaces them in flight)."""
        return self.sim.params

    # ------------------------------------------------------------------ commands (MAVLink)
    def arm(self, i: int, force: bool = False) -> bool:
        s = self.v[i]
        if s.armed:
            return True
        if not s.landed and not force:
            return False
        s.armed, s.armed_t, s.takeoff, s.spool_t, s.has_flown = True, self.sim.time, TKO_SPOOLUP, 0.0, False
        s.home = tuple(self.sim.X[i, layout.X_NED_POS:layout.X_NED_POS + 3])
        # the mode chosen before arming takes effect (MAVROS's order: stream, OFFBOARD, then arm)
        self._apply_mode(i)
        self.sim.events.append(Event(self.sim.time, i, "arm"))
        return True

    def disarm(self, i: int, force: bool = False, reason: str = "command") -> bool:
        s = self.v[i]
        if not s.armed:
            return True
        if not s.landed and not force:
            return False  # PX4 refuses to disarm in flight without force
        s.armed, s.takeoff = False, TKO_DISARMED
        self.sim.X[i, layout.X_MODE] = layout.MODE_DISARMED
        self.sim.events.append(Event(self.sim.time, i, "disarm", reason))
        return True

    def set_mode(self, i: int, nav: str) -> bool:
        """Switch navigation state; OFFBOARD needs a setpoint younger than COM_OF_LOSS_T."""
        s = self.v[i]
        if nav not in NAV_STATES:
            return False
        if nav == "OFFBOARD":
            rec = self.sim.receivers[i]
            if self.sim.time - rec.last_time > self.p["COM_OF_LOSS_T"]:
                return False
        if nav == "AUTO.TAKEOFF":
            s.takeoff_z = s.home[2] - MIS_TAKEOFF_ALT
        s.nav = nav
        s.failsafe = False
        if s.armed:
            self._apply_mode(i)
        self.sim.events.append(Event(self.sim.time, i, "mode", nav))
        return True

    # ------------------------------------------------------------------------- the loop
    def tick(self, dt: float) -> None:
        _, world_contact = self.sim.contacts()
        for i in range(self.sim.n):
            self._land_detector(i, bool(world_contact[i]), dt)
            s = self.v[i]
            if not s.armed:
                continue
            if s.nav == "OFFBOARD" and self.sim.X[i, layout.X_MODE] == layout.MODE_HOLD:
                s.failsafe = True  # Sim enforced COM_OF_LOSS_T (an `offboard_loss` event)
                s.nav = "AUTO.LOITER"
            self._takeoff_state(i, dt)
            if s.nav == "AUTO.TAKEOFF" and s.takeoff == TKO_FLIGHT and \
                    abs(self.sim.X[i, layout.X_NED_POS + 2] - s.takeoff_z) < 0.2:
                self.set_mode(i, "AUTO.LOITER")
            if s.landed and s.has_flown and self.sim.time - s.landed_t >= COM_DISARM_LAND:
                self.disarm(i, reason="landed")
            elif not s.has_flown and self.sim.time - s.armed_t >= self.p["COM_DISARM_PRFLT"] > 0:
                self.disarm(i, reason="no takeoff")

    def _land_detector(self, i: int, contact: bool, dt: float) -> None:
        s = self.v[i]
        slow = abs(self.sim.velocities()[i, 2]) < 0.3
        thrust = -self.sim.X[i, layout.X_POS_OUT + 15]  # collective, normalized
        hover = self.p["MPC_THR_HOVER"]
        low_throttle = thrust <= 0.3 * hover or not s.armed  # MulticopterLandDetector's bound
        s.contact_t = s.contact_t + dt if (contact and slow and low_throttle) else 0.0
        landed = s.contact_t >= LAND_CONTACT_TIME or (not s.armed and contact)
        if not s.armed and not contact and s.landed and abs(self.sim.velocities()[i, 2]) < 0.3:
            landed = True  # PX4's land detector: disarmed on (or within mm of) the ground is landed
        if landed and not s.landed:
            s.landed_t = self.sim.time
            self.sim.events.append(Event(self.sim.time, i, "landed"))
        s.landed = landed
        x = self.sim.X[i]
        # the hover-thrust estimate runs only off the ground: on it, thrust moves nothing
        x[layout.X_IN_AIR] = 0.0 if landed or contact or not s.armed else 1.0
        if landed:  # PX4 resets the hover thrust to MPC_THR_HOVER while not flying
            from cacda_bench.px4.hover_thrust import H_SIZE, initial_state

            x[layout.X_HTE:layout.X_HTE + H_SIZE] = initial_state(self.p["MPC_THR_HOVER"],
                                                                self.p["HTE_HT_ERR_INIT"])

    def _want_takeoff(self, i: int) -> bool:
        s = self.v[i]
        if s.nav == "AUTO.TAKEOFF":
            return True
        if s.nav == "OFFBOARD":
            sp = self.sim.receivers[i].setpoint
            z = self.sim.X[i, layout.X_NED_POS + 2]
            return bool((math.isfinite(sp[5]) and sp[5] < 0.0) or (math.isfinite(sp[2]) and sp[2] < z - 0.1)
                        or (math.isfinite(sp[8]) and sp[8] < 0.0))
        return False

    def _takeoff_state(self, i: int, dt: float) -> None:
        s = self.v[i]
        x = self.sim.X[i]
        if s.takeoff == TKO_SPOOLUP:
            s.spool_t += dt
            if s.spool_t >= self.p["COM_SPOOLUP_TIME"]:
                s.takeoff = TKO_READY
        elif s.takeoff == TKO_READY and self._want_takeoff(i):
            s.takeoff, s.ramp = TKO_RAMPUP, 0.0
        elif s.takeoff == TKO_RAMPUP:
            s.ramp += dt / self.p["MPC_TKO_RAMP_T"]
            if s.ramp >= 1.0:
                s.takeoff = TKO_FLIGHT
        if not s.landed and s.takeoff >= TKO_RAMPUP:
            s.has_flown = True
        elif s.takeoff == TKO_FLIGHT and s.landed and s.has_flown:
            s.takeoff = TKO_READY
        climb = self.p["MPC_TKO_SPEED"] if s.nav == "AUTO.TAKEOFF" else self.p["MPC_Z_VEL_MAX_UP"]
        vz_init = -GRAVITY / self.p["MPC_Z_VEL_P_ACC"]
        if s.takeoff < TKO_RAMPUP:
            x[layout.X_LIM_VZ_UP] = vz_init
        elif s.takeoff == TKO_RAMPUP:
            x[layout.X_LIM_VZ_UP] = vz_init + (climb - vz_init) * min(s.ramp, 1.0)
        else:
            x[layout.X_LIM_VZ_UP] = climb
        flight = s.takeoff == TKO_FLIGHT
        x[layout.X_LIM_THR_MIN] = self.p["MPC_THR_MIN"] if flight else 1e-3
        tilt = self.p["MPC_TILTMAX_AIR"] if flight else self.p["MPC_TILTMAX_LND"]
        x[layout.X_LIM_TILT] = math.radians(tilt)
        x[layout.X_PRE_TAKEOFF] = 1.0 if s.takeoff < TKO_RAMPUP else 0.0

    def _set_hold(self, i: int) -> None:
        x = self.sim.X[i]
        x[layout.X_HOLD_POS:layout.X_HOLD_POS + 3] = x[layout.X_NED_POS:layout.X_NED_POS + 3]
        x[layout.X_HOLD_YAW] = quat_yaw(x[layout.X_Q:layout.X_Q + 4])
        x[layout.X_MODE] = layout.MODE_HOLD

    def _apply_mode(self, i: int) -> None:
        s = self.v[i]
        x = self.sim.X[i]
        if s.nav == "OFFBOARD":
            x[layout.X_MODE] = layout.MODE_OFFBOARD
            x[layout.X_SP:layout.X_SP + 11] = self.sim.receivers[i].setpoint
        elif s.nav == "AUTO.LAND":
            self._set_hold(i)
            x[layout.X_MODE] = layout.MODE_LAND
        elif s.nav == "AUTO.TAKEOFF":
            self._set_hold(i)
            x[layout.X_HOLD_POS:layout.X_HOLD_POS + 2] = s.home[0:2]
            x[layout.X_HOLD_POS + 2] = s.takeoff_z
        else:
            self._set_hold(i)

    def landed_state(self, i: int) -> int:
        """MAV_LANDED_STATE: ON_GROUND 1, IN_AIR 2, TAKEOFF 3, LANDING 4."""
        s = self.v[i]
        if s.landed or not s.armed:
            return 1
        if s.nav == "AUTO.LAND":
            return 4
        if s.takeoff == TKO_RAMPUP or s.nav == "AUTO.TAKEOFF":
            return 3
        return 2


def yaw_of(sim: Sim, i: int) -> float:
    return float(quat_yaw(np.ascontiguousarray(sim.X[i, layout.X_Q:layout.X_Q + 4])))
