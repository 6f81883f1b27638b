"""`Bench`: the paper's evaluation world — `Sim` plus the LiDAR rings, positioning, neighbour
communication, the offboard side (height PIDs, MAVROS setpoints) and collision monitoring — run
one policy period at a time.

Within each policy period (0.1 s) the loop stops at every tick that something happens:
- offboard ticks (`timing.offboard_hz`): each UAV's [vx, wz] and its height PID's vz, from the
  altitude read with §4.1's N(0, σ_h) noise, go out as MAVROS's body-frame setpoint;
- monitor ticks (`monitor_hz`, 50 Hz): collision events, contacts, the recorded track;
- LiDAR scans (every 25 ms, at the physics step nearest the scan time, like the real sensor's
  asynchronous clock): with `full_scan_rate` every scan is cast (1025 beams, handed to the
  listeners' `on_scan`, e.g. recorders); otherwise only the scans the policy consumes (the one at each
  policy time, 512 decimated beams), which are the same numbers;
- communication broadcasts (`comm.rate_hz`).
Arrival: within d_g = 0.5 m of the goal; an arrived UAV is sent zero velocity and hovers, and
keeps broadcasting.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from cacda_bench.errors import UserInputError
from cacda_bench.model.scene import SceneSpec
from cacda_bench.offboard.height_pid import HeightPid, HeightPidGains
from cacda_bench.offboard.mavros import body_velocity_setpoint
from cacda_bench.sensors.comm import CommConfig, NeighborComm
from cacda_bench.sensors.lidar import DECIMATION, Lidar, LidarConfig
from cacda_bench.sensors.positioning import Positioning, PositioningConfig
from cacda_bench.sim.collisions import CollisionMonitor
from cacda_bench.sim.timing import Timing
from cacda_bench.sim.world import Sim
from cacda_bench.task.observation import LIDAR_FRAMES


class BenchListener:
    """What a recorder sees (override what you need); the bench calls, recorders never call back."""

    def on_start(self, bench: Bench) -> None: ...

    def on_monitor(self, bench: Bench, t: float) -> None: ...

    def on_scan(self, bench: Bench, t: float, readings: np.ndarray) -> None:
        """Every 25 ms scan, 1025 beams (only with `full_scan_rate`)."""

    def on_policy_scan(self, bench: Bench, t: float, readings: np.ndarray) -> None:
        """The scans the policy consumes: at each policy time, the 512 decimated beams."""

    def on_setpoint(self, bench: Bench, t: float, uav: int, msg: object) -> None: ...

    def on_events(self, bench: Bench, events: list) -> None: ...

    def finish(self, bench: Bench, metrics: dict[str, Any]) -> None:
        """The trial is over (or interrupted): `metrics` are its Table 5 figures; write them and close."""


@dataclass(frozen=True)
class BenchConfig:
    """Everything that shapes a trial besides the scene and the seed; saved beside results."""

    timing: Timing = field(default_factory=Timing)
    lidar: LidarConfig = field(default_factory=LidarConfig)
    comm: CommConfig = field(default_factory=CommConfig)
    positioning: PositioningConfig = field(default_factory=PositioningConfig)
    height_noise_std: float = 0.1  # m, §4.1
    height_gains: HeightPidGains = field(default_factory=HeightPidGains)
    monitor_hz: float = 50.0
    arrival_radius: float = 0.5  # m, d_g
    r_s: float = 0.5  # m, eq. 9
    full_scan_rate: bool = False


class Bench:
    def __init__(self, scene: str | Path | SceneSpec, config: BenchConfig | None = None, *,
                 vehicle: str | None = None, params: dict[str, float] | None = None,
                 params_file: str | Path | None = None):
        self.config = cfg = config or BenchConfig()
        self.sim = Sim(scene, vehicle=vehicle, params=params, params_file=params_file, timing=cfg.timing)
        self.scene = self.sim.scene
        self.n = self.sim.n
        t = cfg.timing
        self._monitor_steps = round(1.0 / (cfg.monitor_hz * t.physics_dt))
        if abs(self._monitor_steps * cfg.monitor_hz * t.physics_dt - 1.0) > 1e-9 or \
                t.policy_steps % self._monitor_steps:
            raise ValueError(f"monitor rate {cfg.monitor_hz} Hz must divide the physics and policy rates")
        self.lidar = Lidar(self.sim.model, self.sim.vehicle, self.n, cfg.lidar)
        self.positioning = Positioning(self.n, cfg.positioning)
        self.comm = NeighborComm(self.n, cfg.comm)
        self.monitor = CollisionMonitor(self.scene, cfg.r_s)
        self.goals = np.array([u.goal for u in self.scene.uavs])
        self.starts = np.array([u.start for u in self.scene.uavs])
        self.listeners: list[BenchListener] = []
        self._pids = [HeightPid(cfg.height_gains) for _ in range(self.n)]
        self.reset(0)

    # ------------------------------------------------------------------------------ episode
    def reset(self, seed: int) -> None:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise UserInputError(f"seed {seed!r}: expected a non-negative integer")
        seed = int(seed)  # numpy's integers too, as Python's (the scans' noise keys are taken mod 2**64)
        self.seed = seed
        self.rng = np.random.default_rng(seed)
        self.sim.reset()
        for p in self._pids:
            p.reset()
        self.positioning.reset(self.rng)
        self.comm.reset()
        self.monitor.reset()
        self.actions = np.zeros((self.n, 2))
        self.arrived = np.zeros(self.n, dtype=bool)
        self.arrival_times = np.full(self.n, np.nan)
        self.track: list[np.ndarray] = []
        self.dyn_track: list[np.ndarray] = []
        self.track_times: list[float] = []
        self._last_policy_scan: tuple[int, np.ndarray] | None = None
        self._lidar_stack = np.empty((self.n, LIDAR_FRAMES, len(DECIMATION)), dtype=np.float32)
        self._measured = self.positioning.measure(self.sim.positions(), 0.0, self.rng)
        for listener in self.listeners:
            listener.on_start(self)
        self._broadcast(0.0)
        self._monitor(0.0)
        scan = self._policy_scan()
        self._lidar_stack[:] = scan[:, None, :]
        for listener in self.listeners:
            listener.on_policy_scan(self, 0.0, scan)

    @property
    def time(self) -> float:
        return self.sim.time

    def done(self) -> bool:
        return bool(self.arrived.all()) or self.time >= self.scene.time_limit - 1e-9

    def step(self, actions: np.ndarray) -> None:
        """Hold `actions` (n, 2) [vx m/s, wz rad/s] for one policy period."""
        self.actions = np.where(self.arrived[:, None], 0.0, np.asarray(actions, dtype=float))
        t = self.config.timing
        k0 = self.sim.physics_steps
        ticks: dict[int, list[str]] = {}
        off = t.offboard_steps
        for k in range(0, t.policy_steps, off):
            ticks.setdefault(k, []).append("offboard")
        for k in range(self._monitor_steps, t.policy_steps + 1, self._monitor_steps):
            ticks.setdefault(k, []).append("monitor")
        if self.config.full_scan_rate:
            for k in self._scan_steps(k0, k0 + t.policy_steps):
                ticks.setdefault(k - k0, []).append("scan")
        done = 0
        for k in sorted(ticks):
            if k > done:
                self.sim.advance(k - done)
                done = k
            for what in ticks[k]:
                now = self.sim.time
                if what == "offboard":
                    self._send(1.0 / t.offboard_hz)
                elif what == "monitor":
                    self._monitor(now)
                else:
                    self._full_scan(now)
        if done < t.policy_steps:
            self.sim.advance(t.policy_steps - done)
        # policy-time scan, pushed into the 3-frame stack (oldest first)
        scan = self._policy_scan()
        self._lidar_stack[:, :-1] = self._lidar_stack[:, 1:]
        self._lidar_stack[:, -1] = scan
        for listener in self.listeners:
            listener.on_policy_scan(self, self.sim.time, scan)

    # ---------------------------------------------------------------------------- internals
    def _scan_steps(self, k_from: int, k_to: int) -> list[int]:
        """Physics steps in (k_from, k_to] nearest the scan times j·scan_period."""
        dt = self.config.timing.physics_dt
        period = self.config.lidar.scan_period
        out: list[int] = []
        j = math.floor(k_from * dt / period + 1e-9) + 1
        while True:
            k = round(j * period / dt)
            if k > k_to:
                return out
            if k > k_from:
                out.append(k)
            j += 1

    def _send(self, dt: float) -> None:
        pos = self.sim.positions()
        noise = self.rng.normal(0.0, self.config.height_noise_std, self.n) \
            if self.config.height_noise_std > 0 else np.zeros(self.n)
        ms = int(self.sim.time * 1000)
        for i in range(self.n):
            vz = self._pids[i].update(self.scene.altitude, pos[i, 2] + noise[i], dt)
            vx, wz = self.actions[i]
            msg = body_velocity_setpoint(vx, 0.0, vz, wz, target_system=i + 1, time_boot_ms=ms)
            self.sim.send(i, msg)
            for listener in self.listeners:
                listener.on_setpoint(self, self.sim.time, i, msg)

    def _broadcast(self, now: float) -> None:
        self._measured = self.positioning.measure(self.sim.positions(), now, self.rng)
        self.comm.broadcast(now, self._measured[:, :2], self.sim.positions()[:, :2], self.rng)

    def _monitor(self, now: float) -> None:
        xy = self.sim.positions()[:, :2]
        uu, uw = self.sim.contacts()
        new = self.monitor.update(now, xy, self.sim.dynamic_positions(), uu, uw)
        for listener in self.listeners:
            listener.on_monitor(self, now)
            if new:
                listener.on_events(self, new)
        self.track.append(self.sim.positions().copy())
        self.dyn_track.append(self.sim.dynamic_positions())
        self.track_times.append(now)
        d = np.hypot(*(xy - self.goals).T)
        newly = (d < self.config.arrival_radius) & ~self.arrived
        self.arrival_times[newly] = now
        self.arrived |= newly
        if now + 1e-9 >= self.comm.next_broadcast:
            self._broadcast(now)
        self.comm.deliver(now)

    def _kinematics(self) -> None:
        # after mj_step the poses are those before the step; scans need the current ones
        mujoco.mj_kinematics(self.sim.model, self.sim.data)

    def _scan_key(self, now: float) -> tuple[int, int]:
        """The noise of scan j depends on (seed, j) alone, whichever scans are cast."""
        return self.seed, round(now / self.config.lidar.scan_period)

    def _full_scan(self, now: float) -> None:
        self._kinematics()
        readings = self.lidar.readings(self.lidar.raw(self.sim.data), self._scan_key(now))
        for bl in self.listeners:
            bl.on_scan(self, now, readings)
        if abs(now / self.config.timing.policy_dt - round(now / self.config.timing.policy_dt)) < 1e-9:
            self._last_policy_scan = (self.sim.physics_steps, readings[:, DECIMATION])

    def _policy_scan(self) -> np.ndarray:
        cached = self._last_policy_scan
        if cached is not None and cached[0] == self.sim.physics_steps:
            return cached[1]
        self._kinematics()
        now = self.sim.time
        if self.config.full_scan_rate and self.sim.physics_steps == 0:
            readings = self.lidar.readings(self.lidar.raw(self.sim.data), self._scan_key(now))
            for bl in self.listeners:
                bl.on_scan(self, now, readings)
            return readings[:, DECIMATION]
        return self.lidar.readings(self.lidar.raw(self.sim.data, DECIMATION), self._scan_key(now),
                                   DECIMATION)

    # ------------------------------------------------------------------------- observation
    def observation(self, i: int) -> dict[str, np.ndarray]:
        """Eq. 5 for UAV i (task.observation's layout)."""
        own = self._measured[i, :2]
        yaw = float(self.sim.yaws()[i])
        c, s = math.cos(yaw), math.sin(yaw)
        g = self.goals[i] - own
        neighbor, _ = self.comm.observe(i, own, yaw)
        v = self.sim.velocities()[i]
        return {
            "lidar": self._lidar_stack[i].copy(),
            "goal": np.array([c * g[0] + s * g[1], -s * g[0] + c * g[1]], dtype=np.float32),
            "neighbor": neighbor.astype(np.float32),
            "velocity": np.array([c * v[0] + s * v[1], self.sim.body_rates()[i, 2]], dtype=np.float32),
        }

    def tracks(self) -> tuple[np.ndarray, np.ndarray]:
        """(T,) s and (T, n, 3) m ENU: the monitor-rate record of positions since reset."""
        return np.array(self.track_times), np.array(self.track)
