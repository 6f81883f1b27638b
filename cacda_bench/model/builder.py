"""Compose a world from a scene file and a vehicle asset with MjSpec.

MjSpec is the tool here rather than dm_control's `mjcf`: it is MuJoCo's own editor, attaches a
vehicle N times with a name prefix (`uav3/motor0`) without string templating, and compiles in
C++; dm_control's `mjcf` would add an lxml round-trip per build for the same result.
"""

from __future__ import annotations

import math
from functools import cache

import mujoco

from cacda_bench.model.scene import Circle, Footprint, SceneSpec
from cacda_bench.model.vehicle import VehicleAsset
from cacda_bench.paths import assets_dir

GRAVITY = 9.8066  # m/s^2, Gazebo-classic worlds/empty.world


def uav_prefix(i: int) -> str:
    """Name prefix of UAV i's elements in the composed model (`uav0/`, `uav1/`, ...)."""
    return f"uav{i}/"


def yaw_quat(yaw: float) -> list[float]:
    """(w, x, y, z) of a rotation by yaw (rad) about world z."""
    return [math.cos(yaw / 2.0), 0.0, 0.0, math.sin(yaw / 2.0)]


@cache
def _ring_spec() -> mujoco.MjSpec:
    return mujoco.MjSpec.from_file(str(assets_dir() / "ust05lx" / "ust05lx.xml"))


def lidar_spec(rangefinders: bool = True) -> mujoco.MjSpec:
    """The UST-05LX ring (assets/ust05lx/ust05lx.xml), with one rangefinder per beam site
    (`range_NNNN` on `beam_NNNN`) unless `rangefinders` is False."""
    spec = _ring_spec().copy()
    if rangefinders:
        for site in list(spec.sites):
            if site.name.startswith("beam_"):
                spec.add_sensor(name="range_" + site.name[5:], type=mujoco.mjtSensor.mjSENS_RANGEFINDER,
                                objtype=mujoco.mjtObj.mjOBJ_SITE, objname=site.name,
                                intprm=[1, 0, 0])  # data spec: distance, as MJCF's default
    return spec


def lidar_case_spec() -> mujoco.MjSpec:
    """The ring's body and case geom without its 1025 beam sites and rangefinders.

    MuJoCo computes every site's pose at every step (~60 µs for six rings), so the stepping world
    carries the case only; the beams are cast by the batched path from the same geometry, and
    the full ring (`rangefinders=True`) is the reference it is tested against."""
    ring = _ring_spec()
    spec = mujoco.MjSpec()
    body = spec.worldbody.add_body(name="lidar")
    for g in ring.geoms:
        body.add_geom(name=g.name, type=g.type, size=list(g.size), pos=list(g.pos),
                      quat=list(g.quat), contype=g.contype, conaffinity=g.conaffinity,
                      group=g.group, density=g.density, rgba=list(g.rgba))
    return spec


def build_spec(scene: SceneSpec, vehicle: VehicleAsset, physics_dt: float,
               rangefinders: bool = False) -> mujoco.MjSpec:
    """World spec: ground, light, obstacles, and one vehicle per scene UAV at its start, at the
    altitude, each carrying the LiDAR on its `lidar_mount` site: the case only, or with
    `rangefinders` the full ring of rangefinder sensors (disabled in the physics step)."""
    spec = mujoco.MjSpec()
    spec.modelname = f"{scene.name}_{vehicle.name}"
    spec.option.timestep = physics_dt
    spec.option.gravity = [0.0, 0.0, -GRAVITY]
    spec.option.disableflags |= mujoco.mjtDisableBit.mjDSBL_SENSOR
    spec.compiler.fusestatic = True
    world = spec.worldbody
    world.add_light(pos=[0.0, 0.0, 30.0], dir=[0.0, 0.0, -1.0], diffuse=[0.8, 0.8, 0.8])
    world.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[50.0, 50.0, 0.1],
                   rgba=[0.35, 0.4, 0.35, 1.0])
    add_obstacles(spec, scene)
    base = vehicle.spec()
    ring = lidar_spec() if rangefinders else lidar_case_spec()
    for i, uav in enumerate(scene.uavs):
        frame = world.add_frame(pos=[uav.start[0], uav.start[1], scene.altitude],
                                quat=yaw_quat(uav.yaw))
        spec.attach(base.copy(), prefix=uav_prefix(i), frame=frame)
        body = spec.body(uav_prefix(i) + "base_link")
        mount = spec.site(uav_prefix(i) + "lidar_mount")
        mount_frame = body.add_frame(pos=list(mount.pos), quat=list(mount.quat))
        spec.attach(ring.copy(), prefix=uav_prefix(i), frame=mount_frame)
    return spec


def add_obstacles(spec: mujoco.MjSpec, scene: SceneSpec) -> None:
    """Static footprints extruded from the ground; dynamic ones as bodies on x/y slide joints
    whose velocity the world sets (they move at constant speed with no per-step work)."""
    world = spec.worldbody
    for k, ob in enumerate(scene.obstacles):
        _add_footprint(spec, world, f"obstacle{k}", ob.shape, ob.height, z0=0.0,
                       rgba=[0.15, 0.15, 0.15, 1.0])
    for k, dyn in enumerate(scene.dynamic_obstacles):
        body = world.add_body(name=f"dynamic{k}", pos=[dyn.start[0], dyn.start[1], 0.0])
        spec.add_exclude(bodyname1="world", bodyname2=f"dynamic{k}")  # slides over the ground
        body.add_joint(name=f"dynamic{k}_x", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
        body.add_joint(name=f"dynamic{k}_y", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 1, 0])
        _add_footprint(spec, body, f"dynamic{k}", dyn.shape.centered(), dyn.height, z0=0.0,
                       rgba=[0.95, 0.95, 0.95, 1.0], mass=1000.0)


def _add_footprint(spec: mujoco.MjSpec, parent: mujoco.MjsBody, name: str, shape: Footprint,
                   height: float, z0: float, rgba: list[float], mass: float = 0.0) -> None:
    if isinstance(shape, Circle):
        g = parent.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                            size=[shape.radius, height / 2.0, 0.0],
                            pos=[shape.center[0], shape.center[1], z0 + height / 2.0], rgba=rgba)
    else:
        verts = []
        for x, y in shape.vertices:
            verts += [x, y, z0, x, y, z0 + height]
        spec.add_mesh(name=f"{name}_mesh", uservert=verts)
        g = parent.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"{name}_mesh",
                            rgba=rgba)
    if mass > 0.0:
        g.mass = mass
