"""The paper's height controller (§4.1): the offboard side computes vz from the altitude error.

The paper names a PID but not its gains; ours, chosen and documented here: vz_up =
Kp·e + Ki·∫e dt (D off: the measured altitude carries the §4.1 noise N(0, 0.1 m), and a
derivative of it would inject that noise straight into vz), clamped to ±vz_max with the integrator
frozen while clamped. Kp = 1.0 1/s gives a ~1 s altitude time constant, well inside PX4's
vertical velocity bandwidth (MPC_Z_VEL_P_ACC = 4 rad/s).
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class HeightPidGains:
    kp: float = 1.0  # (m/s)/m
    ki: float = 0.1  # (m/s)/(m s)
    kd: float = 0.0  # (m/s)/(m/s)
    vz_max: float = 1.0  # m/s, symmetric clamp
    i_max: float = 0.5  # m/s, integrator contribution limit


class HeightPid:
    """State: integral and last error. `update` is called once per offboard setpoint."""

    def __init__(self, gains: HeightPidGains | None = None):
        self.gains = gains or HeightPidGains()
        self.integral = 0.0
        self.last_error: float | None = None

    def reset(self) -> None:
        self.integral = 0.0
        self.last_error = None

    def update(self, altitude_sp: float, altitude_measured: float, dt: float) -> float:
        """vz (m/s, up positive) from the altitude setpoint and the measured altitude (m)."""
        g = self.gains
        e = altitude_sp - altitude_measured
        d = 0.0 if self.last_error is None or dt <= 0.0 else (e - self.last_error) / dt
        self.last_error = e
        vz = g.kp * e + g.ki * self.integral + g.kd * d
        if abs(vz) < g.vz_max:  # conditional integration (anti-windup)
            self.integral += e * dt
            self.integral = max(-g.i_max / max(g.ki, 1e-12),
                                min(g.i_max / max(g.ki, 1e-12), self.integral))
        return max(-g.vz_max, min(g.vz_max, vz))
