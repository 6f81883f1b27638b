"""The scene of an MCAP trial as one Foxglove SceneUpdate: obstacles as extruded footprints, goals, the
UAVs' and the moving obstacles' bodies riding their frames."""

from __future__ import annotations

from typing import Any

from foxglove.messages import (
    Color,
    CubePrimitive,
    CylinderPrimitive,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    TextPrimitive,
    TriangleListPrimitive,
    Vector3,
)

from cacda_bench.model.geometry import Circle
from cacda_bench.record.mcap_encoding import timestamp
from cacda_bench.sim.bench import Bench


def scene_update(bench: Bench) -> SceneUpdate:
    """Obstacles (extruded footprints), goals and the dynamic obstacles' bodies."""
    ents = []
    grey, white, green = (
        Color(r=0.2, g=0.2, b=0.2, a=1.0),
        Color(r=0.95, g=0.95, b=0.95, a=1.0),
        Color(r=0.1, g=0.8, b=0.2, a=1.0),
    )
    ident = Quaternion(x=0, y=0, z=0, w=1)
    for k, o in enumerate(bench.scene.obstacles):
        ents.append(
            SceneEntity(
                id=f"obstacle{k}",
                frame_id="world",
                timestamp=timestamp(0.0),
                **_footprint_primitives(o.shape, o.height, grey, ident),
            )
        )
    for k, d in enumerate(bench.scene.dynamic_obstacles):
        ents.append(
            SceneEntity(
                id=f"dynamic{k}",
                frame_id=f"dynamic{k}",
                frame_locked=True,  # it moves with its frame's transforms
                timestamp=timestamp(0.0),
                **_footprint_primitives(d.shape, d.height, white, ident),
            )
        )
    for i in range(bench.n):  # the UAVs' bodies: a frame and rotors, the R_s disc, a label
        arm, r_s, c = 0.25, bench.config.r_s, uav_color(i)
        rotors = [CylinderPrimitive(pose=pose(sx * arm, sy * arm, 0.05),
                                    size=Vector3(x=0.24, y=0.24, z=0.02), bottom_scale=1.0, top_scale=1.0,
                                    color=c)
                  for sx, sy in ((1, 1), (1, -1), (-1, 1), (-1, -1))]
        disc = CylinderPrimitive(pose=pose(0, 0, 0), size=Vector3(x=2 * r_s, y=2 * r_s, z=0.01),
                                 bottom_scale=1.0, top_scale=1.0, color=Color(r=0.5, g=0.5, b=0.5, a=0.25))
        ents.append(SceneEntity(
            id=f"uav{i}", frame_id=f"uav{i}", frame_locked=True, timestamp=timestamp(0.0),
            cubes=[CubePrimitive(pose=pose(0, 0, 0), size=Vector3(x=0.2, y=0.2, z=0.08), color=c)],
            cylinders=[*rotors, disc],
            texts=[TextPrimitive(pose=pose(0, 0, 0.4), billboard=True, font_size=14, scale_invariant=True,
                                 color=white, text=f"uav{i}")]))
    for i, g in enumerate(bench.goals):
        ents.append(
            SceneEntity(
                id=f"goal{i}",
                frame_id="world",
                timestamp=timestamp(0.0),
                spheres=[
                    SpherePrimitive(
                        pose=Pose(
                            position=Vector3(x=g[0], y=g[1], z=bench.scene.altitude), orientation=ident
                        ),
                        size=Vector3(x=0.3, y=0.3, z=0.3),
                        color=green,
                    )
                ],
            )
        )
    return SceneUpdate(entities=ents)


def pose(x: float, y: float, z: float) -> Pose:
    return Pose(position=Vector3(x=float(x), y=float(y), z=float(z)),
                orientation=Quaternion(x=0, y=0, z=0, w=1))


def uav_color(i: int) -> Color:
    """UAV i's colour (matplotlib's tab10), the same on its body and its path."""
    tab10 = ((0.12, 0.47, 0.71), (1.0, 0.5, 0.05), (0.17, 0.63, 0.17), (0.84, 0.15, 0.16), (0.58, 0.4, 0.74),
             (0.55, 0.34, 0.29), (0.89, 0.47, 0.76), (0.5, 0.5, 0.5), (0.74, 0.74, 0.13), (0.09, 0.75, 0.81))
    r, g, b = tab10[i % 10]
    return Color(r=r, g=g, b=b, a=1.0)


def _footprint_primitives(shape: Any, height: float, color: Color, ident: Quaternion) -> dict[str, Any]:
    if isinstance(shape, Circle):
        return {
            "cylinders": [
                CylinderPrimitive(
                    pose=Pose(
                        position=Vector3(x=shape.center[0], y=shape.center[1], z=height / 2),
                        orientation=ident,
                    ),
                    size=Vector3(x=2 * shape.radius, y=2 * shape.radius, z=height),
                    bottom_scale=1.0,
                    top_scale=1.0,
                    color=color,
                )
            ]
        }
    v = shape.vertices
    pts = []
    n = len(v)
    for a in range(n):  # side walls
        b = (a + 1) % n
        for x, y, z in (
            (v[a][0], v[a][1], 0.0),
            (v[b][0], v[b][1], 0.0),
            (v[b][0], v[b][1], height),
            (v[a][0], v[a][1], 0.0),
            (v[b][0], v[b][1], height),
            (v[a][0], v[a][1], height),
        ):
            pts.append(Point3(x=x, y=y, z=z))
    for a in range(1, n - 1):  # top fan
        for j in (0, a, a + 1):
            pts.append(Point3(x=v[j][0], y=v[j][1], z=height))
    return {
        "triangles": [
            TriangleListPrimitive(
                pose=Pose(position=Vector3(x=0, y=0, z=0), orientation=ident), points=pts, color=color
            )
        ]
    }


