"""The named views of the flat state X (px4/layout.py StateView, Sim.state): each name reads and writes
exactly its block of columns, for one vehicle's row and for every vehicle, through to X itself."""

from __future__ import annotations

import numpy as np

from cacda_bench.px4 import layout
from cacda_bench.px4.layout import STATE_NAMES, StateView

# each name's first column in the compiled cascade's offsets
OFFSETS = {"mode": layout.X_MODE, "setpoint": layout.X_SP, "vel_prev": layout.X_VEL_PREV,
           "gyro_delay": layout.X_GYRO_DELAY, "dgyro_delay": layout.X_DGYRO_DELAY, "gyro": layout.X_GYRO,
           "hover_thrust": layout.X_HTE, "pos_out": layout.X_POS_OUT, "motors": layout.X_U,
           "rotor_speeds": layout.X_OMEGA, "actuation": layout.X_U, "ned_pos": layout.X_NED_POS,
           "ned_vel": layout.X_NED_VEL, "quat": layout.X_Q, "hold_pos": layout.X_HOLD_POS,
           "hold_yaw": layout.X_HOLD_YAW, "lim_thr_min": layout.X_LIM_THR_MIN, "lim_tilt": layout.X_LIM_TILT,
           "lim_vz_up": layout.X_LIM_VZ_UP, "pre_takeoff": layout.X_PRE_TAKEOFF, "in_air": layout.X_IN_AIR}


def _columns(name: str) -> np.ndarray:
    """The columns `name` covers, found by writing through the view of one row."""
    X = np.zeros((3, layout.X_SIZE))
    setattr(StateView(X[1]), name, 1.0)
    assert not X[0].any() and not X[2].any()  # only that vehicle's row
    return np.flatnonzero(X[1])


def test_every_name_covers_one_block_starting_at_its_offset() -> None:
    assert set(STATE_NAMES) == set(OFFSETS)
    for name, start in OFFSETS.items():
        cols = _columns(name)
        assert cols[0] == start and np.array_equal(cols, np.arange(start, start + len(cols))), name
    # the blocks sit between the next offsets of the layout (no name reaches into another block)
    assert len(_columns("setpoint")) == 11 and len(_columns("hover_thrust")) == 6
    assert len(_columns("pos_out")) == 16 and len(_columns("actuation")) == 8
    both = np.concatenate([_columns("motors"), _columns("rotor_speeds")])
    assert np.array_equal(_columns("actuation"), both)


def test_reads_are_views_and_the_all_vehicles_view_reads_every_row() -> None:
    X = np.arange(2 * layout.X_SIZE, dtype=float).reshape(2, layout.X_SIZE)
    every, one = StateView(X), StateView(X[1])
    assert np.array_equal(every.quat, X[:, layout.X_Q:layout.X_Q + 4])
    assert np.array_equal(every.mode, X[:, layout.X_MODE]) and one.mode == X[1, layout.X_MODE]
    one.setpoint[9] = -7.0  # an element of a block, through the read view
    every.mode[0] = layout.MODE_HOLD
    assert X[1, layout.X_SP + 9] == -7.0 and X[0, layout.X_MODE] == layout.MODE_HOLD
    every.in_air = 0.5  # a whole column at once
    assert np.all(X[:, layout.X_IN_AIR] == 0.5)
