"""PX4's commander, navigator and takeoff state machine, as far as an offboard client meets them.

Per vehicle: arming; the navigation state (Hold = AUTO.LOITER, Position (no sticks: holds),
OFFBOARD, AUTO.TAKEOFF, AUTO.LAND); mc_pos_control's takeoff state machine (Takeoff.cpp:
disarmed -> spool-up (COM_SPOOLUP_TIME) -> ready for takeoff -> ramp-up (the upward velocity limit
rises from −g/MPC_Z_VEL_P_ACC to the mode's climb limit over MPC_TKO_RAMP_T) -> flight; before
flight the minimum thrust is 0 and the tilt limit MPC_TILTMAX_LND; before ramp-up the thrust
setpoint is zero and the integrators are reset); a land detector; auto-disarm after landing
(COM_DISARM_LAND) and when no takeoff follows arming (COM_DISARM_PRFLT); the offboard-loss
failsafe (COM_OF_LOSS_T -> Hold).

The land detector is MulticopterLandDetector's (PX4 v1.14): three stages, each entered after its
condition has held for LNDMC_TRIG_TIME / 3 and left at once when it fails (no distance sensor, so no
longer hysteresis): ground contact (low thrust, i.e. at most MPC_THR_MIN + 30 % (60 % with a valid
hover-thrust estimate) of the way to hover thrust, no vertical movement beyond LNDMC_Z_VEL_MAX (x2.5
once landed), no horizontal movement beyond LNDMC_XY_VEL_MAX, and, until maybe-landed, a commanded
descent of at least 1.1 LNDMC_Z_VEL_MAX), maybe landed (thrust at most 10 % of the way from
MPC_THR_MIN to hover, roll/pitch rate below LNDMC_ROT_MAX (x2.5 once landed), ground contact),
landed (maybe landed). Disarmed is landed. Not emulated: the free-fall and ground-effect states.
Simplified, and stated: Hold brakes with a position step to the point of entry (PX4's navigator plans
a jerk-limited stop); AUTO.TAKEOFF climbs to MIS_TAKEOFF_ALT = 2.5 m above the arming point at
MPC_TKO_SPEED and then holds.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from cacda_bench.model.builder import GRAVITY
from cacda_bench.px4 import layout
from cacda_bench.px4.hover_thrust import H_THR, H_VALID, initial_state
from cacda_bench.px4.mathlib import quat_yaw
from cacda_bench.px4.offboard import OffboardReceiver
from cacda_bench.px4.position_control import O_THRUST_BODY_Z

MIS_TAKEOFF_ALT = 2.5  # m
COM_DISARM_LAND = 2.0  # s
NAV_STATES = ("AUTO.LOITER", "POSCTL", "OFFBOARD", "AUTO.TAKEOFF", "AUTO.LAND")
TKO_DISARMED, TKO_SPOOLUP, TKO_READY, TKO_RAMPUP, TKO_FLIGHT = range(5)


@dataclass(frozen=True)
class Event:
    """Something that happened to a UAV: `offboard_loss`, `mode`, `arm`, `disarm`, ..."""

    time: float  # s, sim time
    uav: int
    kind: str
    detail: str = ""


class Vehicles(Protocol):
    """What the commander drives: the simulator (`sim.world.Sim`) as PX4's modules see it."""

    @property
    def n(self) -> int: ...
    @property
    def time(self) -> float: ...
    @property
    def on_ground(self) -> bool: ...
    @property
    def params(self) -> Mapping[str, float]: ...
    @property
    def receivers(self) -> Sequence[OffboardReceiver]: ...
    @property
    def events(self) -> list[Event]: ...

    def state(self, uav: int | None = None) -> layout.StateView: ...


@dataclass
class VehicleState:
    armed: bool = False
    nav: str = "AUTO.LOITER"
    takeoff: int = TKO_DISARMED
    spool_t: float = 0.0
    ramp: float = 0.0
    landed: bool = True
    # the land detector's stages (hysteresis from false: `since` is when the condition began to hold)
    ground_contact: bool = True
    maybe_landed: bool = True
    gc_since: float | None = None
    ml_since: float | None = None
    ld_since: float | None = None
    landed_t: float = 0.0
    armed_t: float = 0.0
    has_flown: bool = False
    home: tuple[float, float, float] = (0.0, 0.0, 0.0)  # NED
    takeoff_z: float = 0.0  # NED target of AUTO.TAKEOFF
    failsafe: bool = False


def _hysteresis(state: bool, since: float | None, want: bool, now: float,
                delay: float) -> tuple[bool, float | None]:
    """PX4's systemlib::Hysteresis with a delay from false to true only: (state, since)."""
    if want == state:
        return state, None
    if not want:
        return False, None
    since = now if since is None else since
    return (True, None) if now - since >= delay - 1e-9 else (False, since)


class Commander:
    """Drives the vehicles through PX4's modes; call `tick(dt)` between `sim.advance` calls."""

    def __init__(self, sim: Vehicles):
        self.sim = sim
        self.v = [VehicleState() for _ in range(sim.n)]
        for i in range(sim.n):
            self.v[i].home = tuple(sim.state(i).ned_pos)
            if not sim.on_ground:  # airborne reset: armed, flying, in OFFBOARD
                self.v[i] = VehicleState(armed=True, nav="OFFBOARD", takeoff=TKO_FLIGHT, landed=False,
                                         ground_contact=False, maybe_landed=False, has_flown=True,
                                         home=self.v[i].home)

    @property
    def p(self) -> Mapping[str, float]:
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
        s.home = tuple(self.sim.state(i).ned_pos)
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
        self.sim.state(i).mode = layout.MODE_DISARMED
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
        for i in range(self.sim.n):
            self._land_detector(i)
            s = self.v[i]
            if not s.armed:
                continue
            x = self.sim.state(i)
            if s.nav == "OFFBOARD" and x.mode == layout.MODE_HOLD:
                s.failsafe = True  # Sim enforced COM_OF_LOSS_T (an `offboard_loss` event)
                s.nav = "AUTO.LOITER"
            self._takeoff_state(i, dt)
            if s.nav == "AUTO.TAKEOFF" and s.takeoff == TKO_FLIGHT and \
                    abs(x.ned_pos[2] - s.takeoff_z) < 0.2:
                self.set_mode(i, "AUTO.LOITER")
            if s.landed and s.has_flown and self.sim.time - s.landed_t >= COM_DISARM_LAND:
                self.disarm(i, reason="landed")
            elif not s.has_flown and self.sim.time - s.armed_t >= self.p["COM_DISARM_PRFLT"] > 0:
                self.disarm(i, reason="no takeoff")

    def _land_detector(self, i: int) -> None:
        """MulticopterLandDetector (module docstring): the three stages from this tick's state, each
        condition computed from the stages as they stood, then every stage's hysteresis updated."""
        s, x, p, now = self.v[i], self.sim.state(i), self.p, self.sim.time
        vel = x.ned_vel
        thrust = -x.pos_out[O_THRUST_BODY_Z]  # the collective thrust setpoint, normalized
        hte_valid = x.hover_thrust[H_VALID] > 0.5
        hover = float(x.hover_thrust[H_THR]) if hte_valid else p["MPC_THR_HOVER"]
        thr_min = p["MPC_THR_MIN"]
        z_max = p["LNDMC_Z_VEL_MAX"] * (2.5 if s.landed else 1.0)
        vertical = not abs(vel[2]) < z_max
        horizontal = math.hypot(vel[0], vel[1]) > p["LNDMC_XY_VEL_MAX"]
        low = thrust <= thr_min + (hover - thr_min) * (0.6 if hte_valid else 0.3)
        sp = x.setpoint
        vz_sp = sp[5] if x.mode == layout.MODE_OFFBOARD else (
            p["MPC_LAND_SPEED"] if x.mode == layout.MODE_LAND else math.nan)
        in_descend = math.isfinite(vz_sp) and vz_sp >= 1.1 * p["LNDMC_Z_VEL_MAX"]
        contact_now = low and (in_descend or s.maybe_landed or s.landed)
        rot_max = math.radians(p["LNDMC_ROT_MAX"]) * (2.5 if s.landed else 1.0)
        rates = x.gyro
        minimum = thrust <= thr_min + (hover - thr_min) * 0.1
        gc_now = not s.armed or (contact_now and not horizontal and not vertical)
        ml_now = not s.armed or (minimum and math.hypot(rates[0], rates[1]) <= rot_max
                                 and s.ground_contact)
        ld_now = not s.armed or s.maybe_landed
        delay = p["LNDMC_TRIG_TIME"] / 3.0
        s.ground_contact, s.gc_since = _hysteresis(s.ground_contact, s.gc_since, gc_now, now, delay)
        s.maybe_landed, s.ml_since = _hysteresis(s.maybe_landed, s.ml_since, ml_now, now, delay)
        landed, s.ld_since = _hysteresis(s.landed, s.ld_since, ld_now, now, delay)
        if landed and not s.landed:
            s.landed_t = now
            self.sim.events.append(Event(now, i, "landed"))
        s.landed = landed
        # the hover-thrust estimate runs only in the air: on the ground, thrust moves nothing
        x.in_air = 0.0 if landed or s.maybe_landed or not s.armed else 1.0
        if landed:  # PX4 resets the hover thrust to MPC_THR_HOVER while not flying
            x.hover_thrust = initial_state(p["MPC_THR_HOVER"], p["HTE_HT_ERR_INIT"])

    def _want_takeoff(self, i: int) -> bool:
        s = self.v[i]
        if s.nav == "AUTO.TAKEOFF":
            return True
        if s.nav == "OFFBOARD":
            sp = self.sim.receivers[i].setpoint
            z = self.sim.state(i).ned_pos[2]
            return bool((math.isfinite(sp[5]) and sp[5] < 0.0) or (math.isfinite(sp[2]) and sp[2] < z - 0.1)
                        or (math.isfinite(sp[8]) and sp[8] < 0.0))
        return False

    def _takeoff_state(self, i: int, dt: float) -> None:
        s = self.v[i]
        x = self.sim.state(i)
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
            x.lim_vz_up = vz_init
        elif s.takeoff == TKO_RAMPUP:
            x.lim_vz_up = vz_init + (climb - vz_init) * min(s.ramp, 1.0)
        else:
            x.lim_vz_up = climb
        flight = s.takeoff == TKO_FLIGHT
        x.lim_thr_min = self.p["MPC_THR_MIN"] if flight else 1e-3
        tilt = self.p["MPC_TILTMAX_AIR"] if flight else self.p["MPC_TILTMAX_LND"]
        x.lim_tilt = math.radians(tilt)
        x.pre_takeoff = 1.0 if s.takeoff < TKO_RAMPUP else 0.0

    def _set_hold(self, i: int) -> None:
        x = self.sim.state(i)
        x.hold_pos = x.ned_pos
        x.hold_yaw = quat_yaw(x.quat)
        x.mode = layout.MODE_HOLD

    def _apply_mode(self, i: int) -> None:
        s = self.v[i]
        x = self.sim.state(i)
        if s.nav == "OFFBOARD":
            x.mode = layout.MODE_OFFBOARD
            x.setpoint = self.sim.receivers[i].setpoint
        elif s.nav == "AUTO.LAND":
            self._set_hold(i)
            x.mode = layout.MODE_LAND
        elif s.nav == "AUTO.TAKEOFF":
            self._set_hold(i)
            x.hold_pos[0:2] = s.home[0:2]
            x.hold_pos[2] = s.takeoff_z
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


def yaw_of(sim: Vehicles, i: int) -> float:
    return float(quat_yaw(np.ascontiguousarray(sim.state(i).quat)))
