"""`Sim`: N vehicles of one asset in a scene, each flown by the emulated PX4 cascade.

The loop, per physics step of `timing.physics_dt`: the compiled cascade (`px4.cascade.step`:
estimates, position loop every `position_div` steps, attitude/rate/allocation every `inner_div`
steps, rotor plant) and then `mujoco.mj_step`. Offboard setpoints arrive through `send` as
MAVLink messages, between steps, as PX4's receiver would take them; COM_OF_LOSS_T is enforced to
the physics step. Instability (a MuJoCo warning or a non-finite state) raises
`SimulationUnstable` naming the UAV and the time.

Reset state: every UAV airborne at the scene's altitude above its start, level, facing its
scene yaw, at rest, rotors at the hover speed, armed in OFFBOARD with a position setpoint at its
start (as if a takeoff had just finished), and the hover-thrust estimate converged to the plant's
hover command. The offboard heartbeat starts at the reset time, so a client must stream setpoints
within COM_OF_LOSS_T or the vehicle holds (an `offboard_loss` event).
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from cacda_bench.errors import SimulationUnstable
from cacda_bench.model.builder import GRAVITY, build_spec, uav_prefix
from cacda_bench.model.scene import SceneSpec, load_scene
from cacda_bench.model.vehicle import load_vehicle
from cacda_bench.px4 import hover_thrust, layout
from cacda_bench.px4 import position_control as pc
from cacda_bench.px4.cascade import biquad_reset, read_estimates, step
from cacda_bench.px4.commander import Event
from cacda_bench.px4.config import build_config
from cacda_bench.px4.frames import vec_enu_to_ned, yaw_enu_to_ned
from cacda_bench.px4.layout import MODE_DISARMED, MODE_HOLD, MODE_OFFBOARD, StateView
from cacda_bench.px4.mathlib import quat_yaw
from cacda_bench.px4.offboard import OffboardReceiver
from cacda_bench.px4.params import Px4Params
from cacda_bench.sim.timing import Timing

log = logging.getLogger(__name__)


def _half_height(m: mujoco.MjModel, d: mujoco.MjData, g: int) -> float:
    """Vertical half-extent of geom g in its current pose (box, cylinder, others by rbound)."""
    R = d.geom_xmat[g].reshape(3, 3)
    t = m.geom_type[g]
    size = m.geom_size[g]
    if t == mujoco.mjtGeom.mjGEOM_BOX:
        return float(np.abs(R[2]) @ size)
    if t == mujoco.mjtGeom.mjGEOM_CYLINDER:
        return float(size[0] * math.hypot(R[2, 0], R[2, 1]) + size[1] * abs(R[2, 2]))
    return float(m.geom_rbound[g])


class Sim:
    """Vehicles of one asset in a scene under the emulated PX4 cascade. See the module docstring.

    Args:
        scene: a scene name (`scenes/<name>.yaml`), a path, or a loaded `SceneSpec`.
        vehicle: asset name; default: the scene's.
        params: PX4 parameter overrides on top of the defaults and the airframe file.
        params_file: a QGroundControl `.params` file applied last.
        timing: loop rates (checked here).
        rangefinders: carry the full LiDAR ring of MuJoCo rangefinder sensors (the reference for
            the batched LiDAR path; slower to step), instead of the case alone.
        on_ground: reset every UAV resting on the ground, disarmed, rotors still, the
            hover-thrust estimate at MPC_THR_HOVER (as PX4 SITL boots) instead of airborne.
    """

    def __init__(self, scene: str | Path | SceneSpec = "hover", *, vehicle: str | None = None,
                 params: dict[str, float] | None = None, params_file: str | Path | None = None,
                 timing: Timing | None = None, rangefinders: bool = False,
                 on_ground: bool = False):
        self.scene = scene if isinstance(scene, SceneSpec) else load_scene(scene)
        self.vehicle = load_vehicle(vehicle or self.scene.vehicle)
        self.timing = timing or Timing()
        self.timing.validate()
        px4 = Px4Params().merged_with_file(self.vehicle.airframe_params)
        if params:
            px4 = px4.replace(**params)
        if params_file is not None:
            px4 = px4.merged_with_file(params_file)
        self.params = px4
        self.spec = build_spec(self.scene, self.vehicle, self.timing.physics_dt, rangefinders)
        self.model = self.spec.compile()
        self.data = mujoco.MjData(self.model)
        self.n = self.scene.n_uavs
        self.on_ground = on_ground
        self._index_model()
        self.C = build_config(px4, self.vehicle, self._rate_hz())
        self.X = np.zeros((self.n, layout.X_SIZE))
        self._all_state = StateView(self.X)  # X is only ever written in place
        self.receivers = [OffboardReceiver(system_id=i + 1) for i in range(self.n)]
        self.events: list[Event] = []
        self._k = 0
        self.reset()

    # ------------------------------------------------------------------ construction helpers
    def _index_model(self) -> None:
        m = self.model
        self.I = np.zeros((self.n, layout.I_SIZE), dtype=np.int64)
        self.body_ids = np.zeros(self.n, dtype=np.int64)
        for i in range(self.n):
            pre = uav_prefix(i)
            jnt = m.joint(pre + "root")
            body = m.body(pre + "base_link")
            ctrl0 = m.actuator(pre + "motor0").id
            for r in range(4):
                if m.actuator(f"{pre}motor{r}").id != ctrl0 + r:
                    raise RuntimeError(f"{pre}: motor actuators are not consecutive")
            self.I[i] = (m.jnt_qposadr[jnt.id], m.jnt_dofadr[jnt.id], body.id, ctrl0)
            self.body_ids[i] = body.id
        # which UAV owns each geom (-1 for the world), for collision flags
        root = m.body_rootid[m.geom_bodyid]
        self.geom_uav = np.full(m.ngeom, -1, dtype=np.int64)
        for i, b in enumerate(self.body_ids):
            self.geom_uav[root == b] = i
        self.dyn_qadr = np.array([m.jnt_qposadr[m.joint(f"dynamic{k}_x").id]
                                  for k in range(len(self.scene.dynamic_obstacles))], dtype=np.int64)
        self.dyn_vadr = np.array([m.jnt_dofadr[m.joint(f"dynamic{k}_x").id]
                                  for k in range(len(self.scene.dynamic_obstacles))], dtype=np.int64)
        qa, va = self.I[:, layout.I_QPOS], self.I[:, layout.I_QVEL]
        self._pos_idx = qa[:, None] + np.arange(3)
        self._quat_idx = qa[:, None] + np.arange(3, 7)
        self._vel_idx = va[:, None] + np.arange(3)
        self._rate_idx = va[:, None] + np.arange(3, 6)
        self._qpos, self._qvel = self.data.qpos, self.data.qvel
        self._ctrl, self._xfrc = self.data.ctrl, self.data.xfrc_applied

    # ------------------------------------------------------------------------------- reset
    def reset(self) -> None:
        """Back to the reset state (module docstring). Deterministic: no randomness here."""
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        self._k = 0
        self.events.clear()
        u_hover = self.vehicle.hover_command(GRAVITY)
        w_hover = self.vehicle.plant.omega_ref(u_hover)
        self.X[:] = 0.0
        for i, uav in enumerate(self.scene.uavs):
            qa = self.I[i, layout.I_QPOS]
            d.qpos[qa:qa + 3] = (uav.start[0], uav.start[1], self.scene.altitude)
            d.qpos[qa + 3:qa + 7] = (math.cos(uav.yaw / 2), 0.0, 0.0, math.sin(uav.yaw / 2))
            x = self.state(i)
            x.mode = MODE_OFFBOARD
            ned = np.empty(3)
            vec_enu_to_ned(d.qpos[qa:qa + 3], ned)
            x.setpoint = np.nan
            x.setpoint[0:3] = ned
            x.setpoint[9] = yaw_enu_to_ned(uav.yaw)
            x.hover_thrust = hover_thrust.initial_state(u_hover, 0.0)
            x.hover_thrust[hover_thrust.H_VAR] = 1e-6
            x.hover_thrust[hover_thrust.H_VALID] = 1.0
            x.motors = u_hover
            x.rotor_speeds = w_hover
            x.lim_thr_min = self.params["MPC_THR_MIN"]
            x.lim_tilt = math.radians(self.params["MPC_TILTMAX_AIR"])
            x.lim_vz_up = self.params["MPC_Z_VEL_MAX_UP"]
            x.in_air = 1.0
            x.pos_out[pc.O_QD:pc.O_QD + 4] = (1.0, 0.0, 0.0, 0.0)
            x.pos_out[pc.O_THRUST_BODY_Z] = -u_hover
            rec = self.receivers[i]
            rec.setpoint = x.setpoint.copy()
            rec.last_time = 0.0
            rec.rejected.clear()
            rec.accepted = 0
        self._dyn_stop_step = []
        for k, dyn in enumerate(self.scene.dynamic_obstacles):
            d.qvel[self.dyn_vadr[k]:self.dyn_vadr[k] + 2] = dyn.velocity(0.0)
            length = float(np.hypot(dyn.end[0] - dyn.start[0], dyn.end[1] - dyn.start[1]))
            self._dyn_stop_step.append(round(length / dyn.speed / self.timing.physics_dt))
        if self.on_ground:
            self._ground_state()
        mujoco.mj_forward(m, d)
        # filters and attitude setpoint start from the reset state, not from zero
        gyro = np.zeros(3)
        for i in range(self.n):
            x = self.state(i)
            read_estimates(self.X[i], d.qpos, d.qvel, self.I[i, 0], self.I[i, 1], gyro)  # the cascade's own
            x.pos_out[pc.O_QD:pc.O_QD + 4] = x.quat
            x.vel_prev = x.ned_vel
            biquad_reset(x.gyro_delay, gyro, self.C[layout.C_GYRO_LPF:layout.C_GYRO_LPF + 5])
            biquad_reset(x.dgyro_delay, np.zeros(3), self.C[layout.C_DGYRO_LPF:layout.C_DGYRO_LPF + 5])
        self._warnings = self._warning_counts()

    def _ground_state(self) -> None:
        """Rest every UAV on the ground (1 mm above its lowest collision geom), disarmed."""
        m, d = self.model, self.data
        mujoco.mj_kinematics(m, d)
        for i in range(self.n):
            geoms = np.flatnonzero((self.geom_uav == i) & (m.geom_contype != 0))
            bottom = min(d.geom_xpos[g, 2] - _half_height(m, d, int(g)) for g in geoms)
            qa = self.I[i, layout.I_QPOS]
            d.qpos[qa + 2] += 0.001 - bottom
            x = self.state(i)
            x.mode = MODE_DISARMED
            x.motors = 0.0
            x.rotor_speeds = 0.0
            x.hover_thrust = hover_thrust.initial_state(self.params["MPC_THR_HOVER"],
                                                        self.params["HTE_HT_ERR_INIT"])
            x.pos_out[pc.O_THRUST_BODY_Z] = 0.0
            x.lim_thr_min = 1e-3
            x.lim_tilt = math.radians(self.params["MPC_TILTMAX_LND"])
            x.lim_vz_up = -GRAVITY / self.params["MPC_Z_VEL_P_ACC"]
            x.pre_takeoff = 1.0
            x.in_air = 0.0
            self.receivers[i].last_time = -math.inf
        mujoco.mj_forward(m, d)

    # ------------------------------------------------------------------------ commanding
    @property
    def time(self) -> float:
        """Sim time, s."""
        return float(self.data.time)

    def send(self, uav: int, msg: Any) -> bool:
        """Deliver a MAVLink SET_POSITION_TARGET_LOCAL_NED to UAV `uav`'s receiver."""
        rec, x = self.receivers[uav], self.state(uav)
        ok = rec.handle(msg, self.time, x.quat)
        if ok and x.mode == MODE_OFFBOARD:
            x.setpoint = rec.setpoint  # trajectory_setpoint only in OFFBOARD
        return ok

    def disarm(self, uav: int) -> None:
        """Disarm at once (motors to zero), as PX4's kill/force-disarm does. Arming, modes and
        takeoff go through `px4.commander.Commander`."""
        self.state(uav).mode = MODE_DISARMED
        self.events.append(Event(self.time, uav, "disarm"))

    def set_offboard(self, uav: int) -> bool:
        """Switch to OFFBOARD; refused (False) without a setpoint younger than COM_OF_LOSS_T."""
        rec, x = self.receivers[uav], self.state(uav)
        if x.mode == MODE_DISARMED or self.time - rec.last_time > self.params["COM_OF_LOSS_T"]:
            return False
        x.mode = MODE_OFFBOARD
        x.setpoint = rec.setpoint
        self.events.append(Event(self.time, uav, "mode", "OFFBOARD"))
        return True

    def _rate_hz(self) -> float:
        return 1.0 / (self.timing.physics_dt * self.timing.inner_div)

    def set_params(self, overrides: dict[str, float]) -> None:
        """Change PX4 parameters in flight (validated as a .params file); the controllers' gains
        and limits take them at the next step, as PX4's modules do on parameter_update."""
        new = self.params.replace(**overrides)
        C = build_config(new, self.vehicle, self._rate_hz())
        self.params = new
        self.C[:] = C

    def mode(self, uav: int) -> str:
        return {MODE_DISARMED: "DISARMED", MODE_OFFBOARD: "OFFBOARD", MODE_HOLD: "HOLD",
                layout.MODE_LAND: "LAND"}[float(self.state(uav).mode)]

    def _hold_here(self, uav: int) -> None:
        x = self.state(uav)
        x.hold_pos = x.ned_pos
        x.hold_yaw = quat_yaw(x.quat)

    # --------------------------------------------------------------------------- stepping
    def advance(self, n_steps: int) -> None:
        """Run n physics steps, enforcing COM_OF_LOSS_T at step resolution."""
        loss_t = self.params["COM_OF_LOSS_T"]
        dt = self.timing.physics_dt
        mode = self.state().mode
        while n_steps > 0:
            chunk = n_steps
            for i in range(self.n):
                if mode[i] == MODE_OFFBOARD:
                    deadline = self.receivers[i].last_time + loss_t
                    steps_left = math.floor((deadline - self.time) / dt + 1e-9) + 1
                    chunk = max(1, min(chunk, steps_left))
            for k, stop in enumerate(self._dyn_stop_step):
                if stop > self._k:
                    chunk = min(chunk, stop - self._k)
            self._run(chunk)
            n_steps -= chunk
            for k, stop in enumerate(self._dyn_stop_step):
                if stop == self._k:  # arrived at its end: stop exactly there
                    dyn = self.scene.dynamic_obstacles[k]
                    qa, va = self.dyn_qadr[k], self.dyn_vadr[k]
                    self.data.qpos[qa:qa + 2] = (dyn.end[0] - dyn.start[0], dyn.end[1] - dyn.start[1])
                    self.data.qvel[va:va + 2] = 0.0
            for i in range(self.n):
                if mode[i] == MODE_OFFBOARD and self.time - self.receivers[i].last_time > loss_t:
                    self._hold_here(i)
                    mode[i] = MODE_HOLD
                    self.events.append(Event(self.time, i, "offboard_loss",
                                             f"no setpoint for {loss_t:g} s: hold"))
                    log.info("uav%d: offboard loss at t=%.3f s, holding", i, self.time)
        self._check_stable()

    def _run(self, n: int) -> None:
        m, d = self.model, self.data
        X, C, I = self.X, self.C, self.I
        qpos, qvel, ctrl, xfrc = self._qpos, self._qvel, self._ctrl, self._xfrc
        pos_div, inner_div, dt = self.timing.position_div, self.timing.inner_div, self.timing.physics_dt
        k = self._k
        for _ in range(n):
            step(k, pos_div, inner_div, dt, X, C, I, qpos, qvel, ctrl, xfrc)
            mujoco.mj_step(m, d)
            k += 1
        self._k = k

    def _warning_counts(self) -> np.ndarray:
        return np.array(self.data.warning.number)

    def _check_stable(self) -> None:
        """Raise on a new MuJoCo warning or a non-finite state, naming the UAV and the time.

        MuJoCo resets the data after a bad qpos/qvel/qacc and restarts its clock, so the time of
        the failure is recovered from our own step count."""
        d = self.data
        # fast path: no new warning and a finite state (a sum is finite iff every term is, short
        # of an overflow, which the slow path below tells apart)
        if not np.any(d.warning.number > self._warnings) and np.isfinite(
                d.qpos.sum() + d.qvel.sum() + self.state().actuation.sum()):  # commands, rotor speeds
            return
        counts = self._warning_counts()
        new = np.flatnonzero(counts > self._warnings)
        if new.size == 0 and np.isfinite(d.qpos).all() and np.isfinite(d.qvel).all() \
                and np.isfinite(self.state().actuation).all():
            return
        bad_uav = -1
        for i in range(self.n):
            qa, va = self.I[i, 0], self.I[i, 1]
            if not (np.all(np.isfinite(d.qpos[qa:qa + 7])) and np.all(np.isfinite(d.qvel[va:va + 6]))
                    and np.all(np.isfinite(self.state(i).actuation))):
                bad_uav = i
                break
        t = self._k * self.timing.physics_dt
        names = [mujoco.mjtWarning(j).name for j in new]
        for j in new:
            w = mujoco.mjtWarning(j)
            info = int(self.data.warning[j].lastinfo)
            if w == mujoco.mjtWarning.mjWARN_BADQPOS:
                owners = np.flatnonzero((self.I[:, 0] <= info) & (info < self.I[:, 0] + 7))
            elif w in (mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQACC):
                owners = np.flatnonzero((self.I[:, 1] <= info) & (info < self.I[:, 1] + 6))
            else:
                owners = np.array([], dtype=int)
            if owners.size and bad_uav < 0:
                bad_uav = int(owners[0])
            if w in (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                     mujoco.mjtWarning.mjWARN_BADQACC):
                t -= float(self.data.time)  # MuJoCo restarted its clock at the reset
        who = f"uav{bad_uav}" if bad_uav >= 0 else "the world"
        self._warnings = counts
        raise SimulationUnstable(
            f"unstable physics at t={t:.3f} s in {who}: {', '.join(names) or 'non-finite state'}")

    # ------------------------------------------------------------------------- read-outs
    def state(self, uav: int | None = None) -> StateView:
        """Named views of the PX4 state X (px4/layout.py): of UAV `uav`, or of every UAV (None)."""
        return self._all_state if uav is None else StateView(self.X[uav])

    @property
    def physics_steps(self) -> int:
        """Physics steps since the last reset (the bench's clock of scans and caches)."""
        return self._k

    @property
    def pos_idx(self) -> np.ndarray:
        """(n, 3) indices of each UAV's position in qpos (world ENU): qpos-shaped records read by them."""
        return self._pos_idx

    @property
    def quat_idx(self) -> np.ndarray:
        """(n, 4) indices of each UAV's attitude quaternion (w, x, y, z) in qpos."""
        return self._quat_idx

    @property
    def vel_idx(self) -> np.ndarray:
        """(n, 3) indices of each UAV's linear velocity in qvel (world ENU)."""
        return self._vel_idx

    def positions(self) -> np.ndarray:
        """(n, 3) float64, m, world ENU."""
        return self.data.qpos[self._pos_idx]

    def velocities(self) -> np.ndarray:
        """(n, 3) float64, m/s, world ENU."""
        return self.data.qvel[self._vel_idx]

    def body_rates(self) -> np.ndarray:
        """(n, 3) float64, rad/s, body FLU."""
        return self.data.qvel[self._rate_idx]

    def yaws(self) -> np.ndarray:
        """(n,) float64, rad, ENU heading (from east, counter-clockwise)."""
        q = self.data.qpos[self._quat_idx]
        w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
        return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))

    def dynamic_positions(self) -> np.ndarray:
        """(k, 2) float64, m ENU: centres of the dynamic obstacles."""
        out = np.empty((len(self.dyn_qadr), 2))
        for k, dyn in enumerate(self.scene.dynamic_obstacles):
            qa = self.dyn_qadr[k]
            out[k] = (dyn.start[0] + self.data.qpos[qa], dyn.start[1] + self.data.qpos[qa + 1])
        return out

    def contacts(self) -> tuple[np.ndarray, np.ndarray]:
        """Per UAV: (touching another UAV, touching the world), (n,) bool each."""
        uav_uav = np.zeros(self.n, dtype=bool)
        uav_world = np.zeros(self.n, dtype=bool)
        if self.data.ncon == 0:
            return uav_uav, uav_world
        g = self.data.contact.geom[: self.data.ncon]
        a, b = self.geom_uav[g[:, 0]], self.geom_uav[g[:, 1]]
        both = (a >= 0) & (b >= 0) & (a != b)
        uav_uav[a[both]] = True
        uav_uav[b[both]] = True
        uav_world[a[(a >= 0) & (b < 0)]] = True
        uav_world[b[(b >= 0) & (a < 0)]] = True
        return uav_uav, uav_world
