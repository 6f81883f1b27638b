"""Compose a world from a scene file and a vehicle asset with MjSpec.

MjSpec is the tool here rather than dm_control's `mjcf`: it is MuJoCo's own editor, attaches a
vehicle N times with a name prefix (`uav3/motor0`) without string templating, and compiles in
C++; dm_control's `mjcf` would add an lxml round-trip per build for the same result.
"""

from __future__ import annotations

import math

import mujoco

from cacda_bench.model.scene import SceneSpec
from cacda_bench.model.vehicle import VehicleAsset

GRAVITY = 9.8066  # m/s^2, Gazebo-classic worlds/empty.world


def uav_prefix(i: int) -> str:
    """Name prefix of UAV i's elements in the composed model (`uav0/`, `uav1/`, ...)."""
    return f"uav{i}/"


def yaw_quat(yaw: float) -> list[float]:
    """(w, x, y, z) of a rotation by yaw (rad) about world z."""
    return [math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0)]


def build_spec(scene: SceneSpec, vehicle: VehicleAsset, physics_dt: float) -> mujoco.MjSpec:
    """World spec: ground, light, and one vehicle per scene UAV at its start, at the altitude."""
    spec = mujoco.MjSpec()
    spec.modelname = f"{scene.name}_{vehicle.name}"
    spec.option.timestep = physics_dt
    spec.option.gravity = [0.0, 0.0, -GRAVITY]
    world = spec.worldbody
    world.add_light(pos=[0.0, 0.0, 30.0], dir=[0.0, 0.0, -1.0], diffuse=[0.8, 0.8, 0.8])
    world.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[50.0, 50.0, 0.1],
                   rgba=[0.35, 0.4, 0.35, 1.0])
    base = vehicle.spec()
    for i, uav in enumerate(scene.uavs):
        frame = world.add_frame(pos=[uav.start[0], uav.start[1], scene.altitude],
                                quat=yaw_quat(uav.yaw))
        spec.attach(base.copy(), prefix=uav_prefix(i), frame=frame)
    return spec
