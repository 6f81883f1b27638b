"""`python -m cacda_bench.demo`: a box flown under the paper's offboard path (body-velocity setpoints and
the height PID) through the PX4 cascade tracks what it is told, with nothing refused and nothing
failing; bad flags, and a leg too short to measure its speed, are refused by name with exit 2."""

from __future__ import annotations

import math

import pytest

from cacda_bench.demo import TRANSIENT_S, box_profile, main, run_box
from cacda_bench.errors import UserInputError
from cacda_bench.sim.world import Sim


def test_the_profile_is_four_legs_and_four_quarter_turns() -> None:
    segs = box_profile(5.0, 1.0, 0.5)
    assert segs == [(5.0, 1.0, 0.0), (math.pi, 0.0, 0.5)] * 4
    assert sum(d * w for d, _, w in segs) == pytest.approx(2 * math.pi)  # one full turn
    assert sum(d * v for d, v, _ in segs) == pytest.approx(20.0)


def test_the_box_is_flown_as_commanded() -> None:
    r = run_box(leg_m=3.0, noise_std=0.0)
    timing = Sim("hover").timing
    tick = timing.offboard_steps * timing.physics_dt  # each segment flies whole setpoint periods
    flown = sum(round(d / tick) * tick for d, _, _ in box_profile(3.0, 1.0, 0.5))
    assert r["sim_time_s"] == pytest.approx(flown)
    assert r["offboard_rejected"] == 0 and r["events"] == 0  # no setpoint refused, no failsafe or fault
    # after each transient: the commanded 1 m/s and 0.5 rad/s within 10 %, the altitude held within 0.2 m
    assert abs(r["speed_median_err_m_s"]) < 0.1 and abs(r["yaw_rate_median_err_rad_s"]) < 0.05
    assert r["altitude_max_abs_err_m"] < 0.2
    assert r["box_closure_err_m"] < 0.1 * 4 * 3.0  # back within a tenth of the path's length


def test_the_cli_prints_what_it_measured(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--leg", "2"]) == 0
    out = capsys.readouterr().out
    assert "box_closure_err_m" in out and "real_time_factor" in out


@pytest.mark.parametrize(("argv", "message"), [
    (["--speed", "1.5"], "--speed 1.5 must lie in (0, 1] m/s"),
    (["--leg", "0"], "--leg 0.0 must be > 0 m"),
    (["--leg", "1"], f"--leg 1 at --speed 1 lasts 1 s, not longer than the {TRANSIENT_S:g} s transient"),
    (["--scene", "nope", "--leg", "2"], "unknown scene 'nope'"),
])
def test_bad_flags_are_refused_by_name(argv: list[str], message: str,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_a_leg_shorter_than_the_transient_is_refused_in_the_library_too() -> None:
    with pytest.raises(UserInputError, match="a 1 m leg at 1 m/s lasts 1 s"):
        run_box(leg_m=1.0)
