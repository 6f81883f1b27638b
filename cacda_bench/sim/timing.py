"""Loop rates and their relations, checked once when a simulator is built."""

from __future__ import annotations

from dataclasses import dataclass

from cacda_bench.errors import UserInputError


def _ratio(period: float, dt: float, what: str) -> int:
    n = round(period / dt)
    if n < 1 or abs(n * dt - period) > 1e-9 * max(1.0, period):
        raise UserInputError(f"timing: {what} period {period:g} s is not a whole number of physics "
                             f"steps of {dt:g} s")
    return n


@dataclass(frozen=True)
class Timing:
    """Rates in Hz and periods in s. Defaults are PX4 SITL's with Gazebo-classic (250 Hz IMU and
    physics, 125 Hz local position) and the paper's 0.1 s policy period."""

    physics_dt: float = 0.004
    rate_hz: float = 250.0  # rate + attitude control, allocation
    position_hz: float = 125.0  # position/velocity control
    offboard_hz: float = 10.0  # setpoint stream: once per policy decision (50 Hz also divides)
    policy_dt: float = 0.1

    @property
    def inner_div(self) -> int:
        return _ratio(1.0 / self.rate_hz, self.physics_dt, "rate loop")

    @property
    def position_div(self) -> int:
        return _ratio(1.0 / self.position_hz, self.physics_dt, "position loop")

    @property
    def offboard_steps(self) -> int:
        return _ratio(1.0 / self.offboard_hz, self.physics_dt, "offboard stream")

    @property
    def policy_steps(self) -> int:
        return _ratio(self.policy_dt, self.physics_dt, "policy")

    def validate(self) -> None:
        """Every relation at once: each loop a whole number of physics steps, position loop a
        whole number of rate-loop periods, policy period a whole number of offboard periods."""
        if not 0.0 < self.physics_dt <= 0.01:
            raise UserInputError(f"timing: physics_dt {self.physics_dt:g} s must lie in (0, 0.01]")
        inner, pos, off, pol = self.inner_div, self.position_div, self.offboard_steps, self.policy_steps
        if pos % inner:
            raise UserInputError("timing: the position loop must run every whole number of rate-loop periods")
        if pol % off:
            raise UserInputError("timing: the policy period must be a whole number of offboard periods")
        if self.offboard_hz < 2.0:
            raise UserInputError("timing: PX4 needs an offboard stream faster than 2 Hz")
