"""The compiled cascade's configuration vector `C` from PX4 parameters, the vehicle's plant and
the rate loop's frequency (layout in px4.layout)."""

from __future__ import annotations

import math

import numpy as np

from cacda_bench.model.vehicle import VehicleAsset
from cacda_bench.px4 import attitude_control, layout, rate_control
from cacda_bench.px4 import position_control as pc
from cacda_bench.px4.allocation import allocation_from_params
from cacda_bench.px4.cascade import biquad_coefficients
from cacda_bench.px4.params import Px4Params


def build_config(params: Px4Params, vehicle: VehicleAsset, rate_hz: float) -> np.ndarray:
    """The compiled cascade's configuration vector `C` (layout in px4.layout)."""
    p = params
    C = np.zeros(layout.C_SIZE)
    C[layout.C_POS:layout.C_POS + pc.C_SIZE] = pc.make_config(
        kp_pos=(p["MPC_XY_P"], p["MPC_XY_P"], p["MPC_Z_P"]),
        kp_vel=(p["MPC_XY_VEL_P_ACC"], p["MPC_XY_VEL_P_ACC"], p["MPC_Z_VEL_P_ACC"]),
        ki_vel=(p["MPC_XY_VEL_I_ACC"], p["MPC_XY_VEL_I_ACC"], p["MPC_Z_VEL_I_ACC"]),
        kd_vel=(p["MPC_XY_VEL_D_ACC"], p["MPC_XY_VEL_D_ACC"], p["MPC_Z_VEL_D_ACC"]),
        vel_horizontal=p["MPC_XY_VEL_MAX"],
        vel_up=p["MPC_Z_VEL_MAX_UP"],  # offboard forces the Z limits (MulticopterPositionControl)
        vel_down=p["MPC_Z_VEL_MAX_DN"],
        thr_min=p["MPC_THR_MIN"],
        thr_max=p["MPC_THR_MAX"],
        thr_xy_margin=p["MPC_THR_XY_MARG"],
        tilt_max=math.radians(p["MPC_TILTMAX_AIR"]),
        hover_thrust=p["MPC_THR_HOVER"],
    )
    C[layout.C_ATT:layout.C_ATT + 4] = attitude_control.make_gains(
        p["MC_ROLL_P"], p["MC_PITCH_P"], p["MC_YAW_P"], p["MC_YAW_WEIGHT"])
    C[layout.C_RATE_LIM:layout.C_RATE_LIM + 3] = np.radians(
        [p["MC_ROLLRATE_MAX"], p["MC_PITCHRATE_MAX"], p["MC_YAWRATE_MAX"]])
    axes = ("ROLL", "PITCH", "YAW")
    gains = rate_control.make_gains(
        p=tuple(p[f"MC_{a}RATE_P"] for a in axes),  # type: ignore[arg-type]
        i=tuple(p[f"MC_{a}RATE_I"] for a in axes),  # type: ignore[arg-type]
        d=tuple(p[f"MC_{a}RATE_D"] for a in axes),  # type: ignore[arg-type]
        ff=tuple(p[f"MC_{a}RATE_FF"] for a in axes),  # type: ignore[arg-type]
        k=tuple(p[f"MC_{a}RATE_K"] for a in axes),  # type: ignore[arg-type]
    )
    C[layout.C_RATE_G:layout.C_RATE_G + 12] = gains.ravel()
    C[layout.C_INT_LIM:layout.C_INT_LIM + 3] = [p["MC_RR_INT_LIM"], p["MC_PR_INT_LIM"],
                                                p["MC_YR_INT_LIM"]]
    alloc = allocation_from_params(p)
    C[layout.C_MIX:layout.C_MIX + 24] = alloc.mix.ravel()
    C[layout.C_ALLOC:layout.C_ALLOC + 24] = alloc.allocated_matrix.ravel()
    C[layout.C_GYRO_LPF:layout.C_GYRO_LPF + 5] = biquad_coefficients(rate_hz, p["IMU_GYRO_CUTOFF"])
    C[layout.C_DGYRO_LPF:layout.C_DGYRO_LPF + 5] = biquad_coefficients(rate_hz, p["IMU_DGYRO_CUTOFF"])
    C[layout.C_VELD_LP] = p["MPC_VELD_LP"]
    C[layout.C_HTE_NOISE] = p["HTE_HT_NOISE"]
    C[layout.C_HTE_GATE] = p["HTE_ACC_GATE"]
    C[layout.C_HTE_VXY] = p["HTE_VXY_THR"]
    C[layout.C_HTE_VZ] = p["HTE_VZ_THR"]
    C[layout.C_USE_HTE] = p["MPC_USE_HTE"]
    pl = vehicle.plant
    C[layout.C_KF] = pl.motor_constant
    C[layout.C_TAU_UP] = pl.time_constant_up
    C[layout.C_TAU_DN] = pl.time_constant_down
    C[layout.C_W_MAX] = pl.max_rot_velocity
    C[layout.C_CMD_SCALE] = pl.input_scaling
    C[layout.C_CMD_OFFSET] = pl.zero_position_armed
    C[layout.C_DRAG] = pl.rotor_drag_coefficient
    C[layout.C_ROLL_MOM] = pl.rolling_moment_coefficient
    C[layout.C_ROTOR_POS:layout.C_ROTOR_POS + 12] = pl.rotor_positions.ravel()
    C[layout.C_ROTOR_DIR:layout.C_ROTOR_DIR + 4] = pl.rotor_direction
    C[layout.C_AXIAL_VMAX] = pl.axial_velocity_zero_thrust
    C[layout.C_LAND_SPEED] = p["MPC_LAND_SPEED"]
    return C
