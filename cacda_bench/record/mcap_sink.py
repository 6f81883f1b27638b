"""A trial as an MCAP file Foxglove opens with no configuration (Foxglove SDK, protobuf
schemas for frames, scans and the scene; JSON with JSON Schema for the rest).

Frames: `world` (ENU, z up) with children `uav{i}` (FLU body) and `dynamic{k}`; scans are in the
`uav{i}` frame with the ring's mount offset as their pose. The file is chunked; `close` writes
the summary, and an interrupted run leaves chunks the mcap reader recovers.
"""

from __future__ import annotations

import json
import logging
import math
from pathlib import Path
from typing import Any

import foxglove
import foxglove.mcap
import numpy as np
import orjson
from foxglove.channels import FrameTransformsChannel, LaserScanChannel, SceneUpdateChannel
from foxglove.messages import (
    Color,
    CylinderPrimitive,
    FrameTransform,
    FrameTransforms,
    LaserScan,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Timestamp,
    TriangleListPrimitive,
    Vector3,
)

from cacda_bench.model.geometry import Circle
from cacda_bench.px4 import layout
from cacda_bench.record import topics
from cacda_bench.sensors.lidar import FOV_DEG
from cacda_bench.sim.bench import Bench, BenchListener

log = logging.getLogger(__name__)


def _ts(t: float) -> Timestamp:
    sec = math.floor(t)
    return Timestamp(sec=int(sec), nsec=round((t - sec) * 1e9) % 1_000_000_000)


def _json(d: dict[str, Any]) -> bytes:
    """JSON bytes of a flat record (orjson: the Python json module costs most of a log call)."""
    return orjson.dumps(d, option=orjson.OPT_SERIALIZE_NUMPY)


def _ns(t: float) -> int:
    return round(t * 1e9)


def _json_schema(name: str, props: dict[str, str]) -> foxglove.Schema:
    schema = {
        "title": name,
        "type": "object",
        "properties": {k: {"type": v} for k, v in props.items()},
        "required": list(props),
    }
    return foxglove.Schema(name=name, encoding="jsonschema", data=json.dumps(schema).encode())


SETPOINT_FIELDS = {
    k: "number"
    for k in ("time_boot_ms", "target_system", "coordinate_frame", "type_mask", "vx", "vy", "vz", "yaw_rate")
}
PX4_FIELDS = {
    "local_position": {k: "number" for k in ("x", "y", "z", "vx", "vy", "vz", "heading")},
    "attitude_setpoint": {k: "number" for k in ("q_d_w", "q_d_x", "q_d_y", "q_d_z", "thrust_body_z")},
    "rates_setpoint": {k: "number" for k in ("roll", "pitch", "yaw")},
    "actuator_motors": {k: "number" for k in ("m0", "m1", "m2", "m3")},
}


class McapSink(BenchListener):
    """Writes one trial to `path` (which must not exist)."""

    def __init__(self, path: Path, full_scans: bool = False):
        self.path = path
        self.full_scans = full_scans
        self.ctx = foxglove.Context()
        # LZ4 chunks: a third of zstd's CPU cost here for files about a third larger
        opts = foxglove.mcap.MCAPWriteOptions(compression=foxglove.mcap.MCAPCompression.Lz4)
        self.writer: Any = foxglove.open_mcap(str(path), context=self.ctx, writer_options=opts)
        self.failed: str | None = None
        self.tf = FrameTransformsChannel(topics.TF, context=self.ctx)
        self.scene = SceneUpdateChannel(topics.SCENE, context=self.ctx)
        self.events = foxglove.Channel(
            topics.EVENTS,
            message_encoding="json",
            context=self.ctx,
            schema=_json_schema(
                "cacda.CollisionEvent",
                {
                    "time": "number",
                    "kind": "string",
                    "uav": "number",
                    "other": "number",
                    "distance": "number",
                },
            ),
        )
        self.metrics = foxglove.Channel(
            topics.METRICS,
            message_encoding="json",
            context=self.ctx,
            schema=_json_schema("cacda.TrialMetrics", {"metrics": "object"}),
        )
        self.scans: list[LaserScanChannel] = []
        self.setpoints: list[foxglove.Channel] = []
        self.px4: list[dict[str, foxglove.Channel]] = []
        self._next: dict[str, float] = {}

    # ---------------------------------------------------------------------------- hooks
    def on_start(self, bench: Bench) -> None:
        n = bench.n
        self.scans = [LaserScanChannel(topics.scan(i), context=self.ctx) for i in range(n)]
        self.setpoints = [
            foxglove.Channel(
                topics.setpoint(i),
                message_encoding="json",
                context=self.ctx,
                schema=_json_schema("cacda.OffboardSetpoint", SETPOINT_FIELDS),
            )
            for i in range(n)
        ]
        self.px4 = [
            {
                name: foxglove.Channel(
                    topics.px4(i, name),
                    message_encoding="json",
                    context=self.ctx,
                    schema=_json_schema(f"cacda.px4.{name}", fields),
                )
                for name, fields in PX4_FIELDS.items()
            }
            for i in range(n)
        ]
        self._mount = np.asarray(bench.lidar._origin_body)
        self._guard(lambda: self.scene.log(scene_update(bench), log_time=0))

    def on_monitor(self, bench: Bench, t: float) -> None:
        sim = bench.sim
        pos, q = sim.positions(), sim.data.qpos[sim._quat_idx]

        def write() -> None:
            ts = _ts(t)
            tfs = [
                FrameTransform(
                    timestamp=ts,
                    parent_frame_id="world",
                    child_frame_id=f"uav{i}",
                    translation=Vector3(x=pos[i, 0], y=pos[i, 1], z=pos[i, 2]),
                    rotation=Quaternion(x=q[i, 1], y=q[i, 2], z=q[i, 3], w=q[i, 0]),
                )
                for i in range(bench.n)
            ]
            tfs += [
                FrameTransform(
                    timestamp=ts,
                    parent_frame_id="world",
                    child_frame_id=f"dynamic{k}",
                    translation=Vector3(x=p[0], y=p[1], z=0.0),
                    rotation=Quaternion(x=0, y=0, z=0, w=1),
                )
                for k, p in enumerate(sim.dynamic_positions())
            ]
            self.tf.log(FrameTransforms(transforms=tfs), log_time=_ns(t))
            for name, rate in topics.ULOG_RATES_HZ.items():
                if t + 1e-9 >= self._next.get(name, 0.0):
                    self._next[name] = self._next.get(name, 0.0) + 1.0 / rate
                    for i in range(bench.n):
                        self.px4[i][name].log(_json(px4_topic(sim.X[i], name)), log_time=_ns(t))

        self._guard(write)

    def on_scan(self, bench: Bench, t: float, readings: np.ndarray) -> None:
        if self.full_scans:
            self._scan(bench, t, readings, math.radians(FOV_DEG / 2.0))

    def on_policy_scan(self, bench: Bench, t: float, readings: np.ndarray) -> None:
        if not self.full_scans:  # beams 0, 2, ..., 1022: from -135° to +135° − 270°/1024
            self._scan(bench, t, readings, math.radians(FOV_DEG / 2.0), math.radians(FOV_DEG / 1024))

    def _scan(self, bench: Bench, t: float, readings: np.ndarray, half: float, gap: float = 0.0) -> None:
        m = self._mount

        def write() -> None:
            for i in range(bench.n):
                self.scans[i].log(
                    LaserScan(
                        timestamp=_ts(t),
                        frame_id=f"uav{i}",
                        pose=Pose(
                            position=Vector3(x=m[0], y=m[1], z=m[2]),
                            orientation=Quaternion(x=0, y=0, z=0, w=1),
                        ),
                        start_angle=-half,
                        end_angle=half - gap,
                        ranges=readings[i].astype(float).tolist(),
                        intensities=[],
                    ),
                    log_time=_ns(t),
                )

        self._guard(write)

    def on_setpoint(self, bench: Bench, t: float, uav: int, msg: Any) -> None:
        self._guard(
            lambda: self.setpoints[uav].log(
                _json({k: float(getattr(msg, k)) for k in SETPOINT_FIELDS}), log_time=_ns(t)
            )
        )

    def on_events(self, bench: Bench, events: list) -> None:
        for e in events:
            self._guard(
                lambda e=e: self.events.log(
                    {"time": e.time, "kind": e.kind, "uav": e.uav, "other": e.other, "distance": e.distance},
                    log_time=_ns(e.time),
                )
            )

    def finish(self, t: float, metrics: dict[str, Any]) -> None:
        clean = json.loads(json.dumps(metrics, default=float).replace("NaN", "null"))
        self._guard(lambda: self.metrics.log({"metrics": clean}, log_time=_ns(t)))
        self.close()

    def close(self) -> None:
        if self.writer is not None:
            try:
                self.writer.close()
            except OSError as exc:
                log.error("%s: could not finish the MCAP file (%s)", self.path, exc)
            self.writer = None

    def _guard(self, fn: Any) -> None:
        """Logging stops, with one clear message, when the disk fills; the trial goes on."""
        if self.failed is not None or self.writer is None:
            return
        try:
            fn()
        except OSError as exc:
            self.failed = f"{self.path}: logging stopped ({exc.strerror or exc}); results are kept"
            log.error(self.failed)


def px4_topic(x: np.ndarray, name: str) -> dict[str, float]:
    """PX4 uORB-like topics from a vehicle's cascade state (NED/FRD, as PX4 logs them)."""
    if name == "local_position":
        p, v = x[layout.X_NED_POS : layout.X_NED_POS + 3], x[layout.X_NED_VEL : layout.X_NED_VEL + 3]
        qq = x[layout.X_Q : layout.X_Q + 4]
        heading = math.atan2(2 * (qq[0] * qq[3] + qq[1] * qq[2]), 1 - 2 * (qq[2] ** 2 + qq[3] ** 2))
        return {"x": p[0], "y": p[1], "z": p[2], "vx": v[0], "vy": v[1], "vz": v[2], "heading": heading}
    if name == "attitude_setpoint":
        o = layout.X_POS_OUT
        return {
            "q_d_w": x[o + 11],
            "q_d_x": x[o + 12],
            "q_d_y": x[o + 13],
            "q_d_z": x[o + 14],
            "thrust_body_z": x[o + 15],
        }
    if name == "rates_setpoint":
        r = x[layout.X_RATE_SP : layout.X_RATE_SP + 3]
        return {"roll": r[0], "pitch": r[1], "yaw": r[2]}
    u = x[layout.X_U : layout.X_U + 4]
    return {f"m{j}": float(u[j]) for j in range(4)}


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
                timestamp=_ts(0.0),
                **_footprint_primitives(o.shape, o.height, grey, ident),
            )
        )
    for k, d in enumerate(bench.scene.dynamic_obstacles):
        ents.append(
            SceneEntity(
                id=f"dynamic{k}",
                frame_id=f"dynamic{k}",
                timestamp=_ts(0.0),
                **_footprint_primitives(d.shape, d.height, white, ident),
            )
        )
    for i, g in enumerate(bench.goals):
        ents.append(
            SceneEntity(
                id=f"goal{i}",
                frame_id="world",
                timestamp=_ts(0.0),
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

