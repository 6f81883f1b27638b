"""A trial as an MCAP file Foxglove opens with no configuration (Foxglove SDK, protobuf
schemas for frames, scans and the scene; the autopilot topics as packed ULog-like structs, a
uint64 timestamp then float32 fields, in the ros1msg encoding; JSON with JSON Schema for the
setpoints, events and metrics).

Frames: `world` (ENU, z up) with children `uav{i}` (FLU body) and `dynamic{k}`; scans are in the
`uav{i}` frame with the ring's mount offset as their pose. The file is chunked; `close` writes
the summary, and an interrupted run leaves chunks the mcap reader recovers.

The sink is here; the hand-written protobuf encoding in `mcap_encoding`, the autopilot's structs in
`mcap_px4`, the scene in `mcap_scene`.
"""

from __future__ import annotations

import gc
import json
import logging
import math
from pathlib import Path
from typing import Any

import foxglove
import foxglove.mcap
import numpy as np
import orjson
from foxglove.channels import SceneUpdateChannel
from foxglove.messages import (
    Color,
    FrameTransforms,
    LaserScan,
    LinePrimitive,
    LinePrimitiveLineType,
    Point3,
    Pose,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    TextPrimitive,
    Vector3,
)

from cacda_bench.record import topics
from cacda_bench.record.mcap_encoding import (
    _frame,
    _frame_head,
    _json_schema,
    _ns,
    _scan_head,
    _ts_field,
    _varint,
    timestamp,
)
from cacda_bench.record.mcap_px4 import PX4_COLUMNS_ALL, PX4_FIELDS, px4_msg_definition, px4_structs
from cacda_bench.record.mcap_scene import pose, scene_update, uav_color
from cacda_bench.sensors.lidar import FOV_DEG
from cacda_bench.sim.bench import Bench, BenchListener

log = logging.getLogger(__name__)

SETPOINT_FIELDS = {
    k: "number"
    for k in ("time_boot_ms", "target_system", "coordinate_frame", "type_mask", "vx", "vy", "vz", "yaw_rate")
}


class McapSink(BenchListener):
    """Writes one trial to `path` (which must not exist)."""

    def __init__(self, path: Path, full_scans: bool = False, flush_s: float = 1.0,
                 metadata: dict[str, str] | None = None):
        self.path = path
        self.full_scans = full_scans
        # Hooks only keep the state; messages are written every `flush_s` of sim time (and at the
        # end) in one tight loop, which costs about 0.6x writing them between physics steps. An
        # interrupted trial loses at most the last `flush_s`.
        self.flush_s = flush_s
        self._ticks: list[tuple[float, np.ndarray, np.ndarray]] = []  # t, qpos, cascade states
        self._sim: Any = None
        self._scans_buf: list[tuple[float, np.ndarray, float, float]] = []
        self._sp_buf: list[tuple[float, int, Any]] = []
        self._flushed_t = 0.0
        self.ctx = foxglove.Context()
        # zstd level 1 on this thread: as cheap as LZ4 here (measured) for files a fifth smaller
        opts = foxglove.mcap.MCAPWriteOptions(compression=foxglove.mcap.MCAPCompression.Zstd,
                                              compression_level=1, compression_threads=0)
        self.writer: Any = foxglove.open_mcap(str(path), context=self.ctx, writer_options=opts)
        self.failed: str | None = None
        if metadata:  # a Metadata record "trial": what flew (method, seed, scene and policy with hashes)
            self.writer.write_metadata("trial", {k: str(v) for k, v in metadata.items()})
        # frames and scans: Foxglove's protobuf schemas, the bytes built by `_frame_transforms` and
        # `_laser_scan` (the SDK's message objects cost most of the logging time; tests decode
        # the bytes with the protobuf decoder and compare with the sim)
        self.tf: Any = foxglove.Channel(topics.TF, message_encoding="protobuf", context=self.ctx,
                                        schema=FrameTransforms.get_schema())
        self.scene = SceneUpdateChannel(topics.SCENE, context=self.ctx)
        self.paths = SceneUpdateChannel(topics.PATHS, context=self.ctx)
        self.collisions = SceneUpdateChannel(topics.COLLISIONS, context=self.ctx)
        self._path_k = 0  # the next path piece's number
        self._path_last: list[tuple[float, float, float]] | None = None  # each UAV's last point so far
        self._n_collisions = 0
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
        self.scans: list[Any] = []
        self.setpoints: list[foxglove.Channel] = []
        self.px4: list[dict[str, foxglove.Channel]] = []
        self._next: dict[str, float] = {}

    # ---------------------------------------------------------------------------- hooks
    def on_start(self, bench: Bench) -> None:
        n = bench.n
        self.scans = [foxglove.Channel(topics.scan(i), message_encoding="protobuf", context=self.ctx,
                                       schema=LaserScan.get_schema()) for i in range(n)]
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
                    message_encoding="ros1",
                    context=self.ctx,
                    schema=foxglove.Schema(name=f"cacda_px4/{name}", encoding="ros1msg",
                                           data=px4_msg_definition(name).encode()),
                )
                for name in PX4_FIELDS
            }
            for i in range(n)
        ]
        self._mount = np.asarray(bench.lidar.mount)
        self._uav_frames = [f"uav{i}" for i in range(n)]
        self._dyn_frames = [f"dynamic{k}" for k in range(len(bench.scene.dynamic_obstacles))]
        self._ident = Quaternion(x=0, y=0, z=0, w=1)
        m = self._mount
        self._scan_pose = Pose(position=Vector3(x=float(m[0]), y=float(m[1]), z=float(m[2])),
                               orientation=self._ident)
        self._frame_heads = [_frame_head(f) for f in self._uav_frames + self._dyn_frames]
        self._scan_heads: dict[tuple[float, float], list[bytes]] = {}
        self._guard(lambda: self.scene.log(scene_update(bench), log_time=0))

    def on_monitor(self, bench: Bench, t: float) -> None:
        if self.failed is not None or self.writer is None:
            return
        sim = bench.sim
        self._sim = sim
        self._ticks.append((t, sim.data.qpos.copy(), sim.X.copy()))
        if t - self._flushed_t >= self.flush_s - 1e-9:
            self.flush()
            self._flushed_t = t

    def flush(self) -> None:
        """Write the kept state as messages, in time order per channel."""
        if self.failed is not None or self.writer is None:
            self._ticks, self._scans_buf, self._sp_buf = [], [], []
            return
        # the block makes tens of thousands of short-lived objects and no reference cycles: the
        # cyclic collector, which would run many times over the trial's live objects, is paused
        gc_was = gc.isenabled()
        gc.disable()
        try:
            self._write_ticks()
            self._write_paths()
            self._write_scans()
            for t, uav, msg in self._sp_buf:
                rec = {k: float(getattr(msg, k)) for k in SETPOINT_FIELDS}
                self.setpoints[uav].log(orjson.dumps(rec), log_time=_ns(t))
        except OSError as exc:
            self._fail(exc)
        finally:
            if gc_was:
                gc.enable()
        self._ticks, self._scans_buf, self._sp_buf = [], [], []

    def _write_ticks(self) -> None:
        if not self._ticks:
            return
        sim = self._sim
        times = [k[0] for k in self._ticks]
        Q = np.array([k[1] for k in self._ticks])  # (T, nq)
        pos, quat = Q[:, sim.pos_idx].tolist(), Q[:, sim.quat_idx].tolist()
        starts = np.array([d.start for d in sim.scene.dynamic_obstacles], dtype=float).reshape(-1, 2)
        dyn = (starts[None] + Q[:, sim.dyn_qadr[:, None] + np.arange(2)]).tolist()
        xs = np.array([k[2] for k in self._ticks])[:, :, PX4_COLUMNS_ALL]  # (T, n, ...)
        due: dict[str, list[int]] = {name: [] for name in topics.ULOG_RATES_HZ}
        for j, t in enumerate(times):  # PX4's logger intervals
            for name, rate in topics.ULOG_RATES_HZ.items():
                if t + 1e-9 >= self._next.get(name, 0.0):
                    self._next[name] = self._next.get(name, 0.0) + 1.0 / rate
                    due[name].append(j)
        ns = [_ns(t) for t in times]
        frames = self._frame_heads
        n = len(self._uav_frames)
        tf = self.tf.base
        for j, t in enumerate(times):
            ts = _ts_field(t)
            parts = [_frame(ts, frames[i], p[0], p[1], p[2], r[1], r[2], r[3], r[0])
                     for i, (p, r) in enumerate(zip(pos[j], quat[j], strict=True))]
            parts += [_frame(ts, frames[n + i], p[0], p[1], 0.0, 0.0, 0.0, 0.0, 1.0)
                      for i, p in enumerate(dyn[j])]
            tf.log(b"".join(parts), ns[j], None)
        # the autopilot topics, channel by channel (each channel's messages in time order)
        for name, js in due.items():
            if not js:
                continue
            raw, size = px4_structs(xs[js], np.asarray(times)[js], name)
            view = memoryview(raw)
            for i in range(n):
                log = self.px4[i][name].base.log
                for r, j in enumerate(js):
                    a = (r * n + i) * size
                    log(bytes(view[a:a + size]), ns[j], None)

    def _write_paths(self) -> None:
        """This flush's piece of every UAV's path (10 Hz points, joined to the previous piece), as new
        entities that are never replaced: a viewer at time t shows the paths up to t."""
        if not self._ticks:
            return
        sim = self._sim
        dt = self._ticks[1][0] - self._ticks[0][0] if len(self._ticks) > 1 else 0.1
        step = max(1, round(0.1 / dt))  # 10 Hz points
        pts = np.array([k[1][sim.pos_idx] for k in self._ticks[::step]] + [self._ticks[-1][1][sim.pos_idx]])
        t_end = self._ticks[-1][0]
        ents = []
        for i in range(pts.shape[1]):
            line = [Point3(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in pts[:, i]]
            if self._path_last is not None:
                x, y, z = self._path_last[i]
                line.insert(0, Point3(x=x, y=y, z=z))
            ents.append(SceneEntity(
                id=f"path{i}/{self._path_k}", frame_id="world", timestamp=timestamp(t_end),
                lines=[LinePrimitive(type=LinePrimitiveLineType.LineStrip, pose=pose(0, 0, 0),
                                     thickness=0.04, scale_invariant=False, points=line,
                                     color=uav_color(i))]))
        self._path_last = [(float(p[0]), float(p[1]), float(p[2])) for p in pts[-1]]
        self._path_k += 1
        self.paths.log(SceneUpdate(entities=ents), log_time=_ns(t_end))

    def _write_scans(self) -> None:
        for t, readings, half, gap in self._scans_buf:
            ts, ns = _ts_field(t), _ns(t)
            head = self._scan_heads.get((half, gap))
            if head is None:
                head = self._scan_heads[(half, gap)] = [
                    _scan_head(frame, self._scan_pose, half, gap) for frame in self._uav_frames]
            body = readings.astype("<f8")
            tag = b"\x32" + _varint(8 * body.shape[1])  # ranges: packed repeated double
            for i in range(len(head)):
                self.scans[i].base.log(ts + head[i] + tag + body[i].tobytes(), ns, None)

    def on_scan(self, bench: Bench, t: float, readings: np.ndarray) -> None:
        if self.full_scans:
            self._scan(bench, t, readings, math.radians(FOV_DEG / 2.0))

    def on_policy_scan(self, bench: Bench, t: float, readings: np.ndarray) -> None:
        if not self.full_scans:  # beams 0, 2, ..., 1022: from -135° to the last kept one, +135° − 2·270°/1024
            self._scan(bench, t, readings, math.radians(FOV_DEG / 2.0), 2.0 * math.radians(FOV_DEG / 1024))

    def _scan(self, bench: Bench, t: float, readings: np.ndarray, half: float, gap: float = 0.0) -> None:
        if self.failed is None and self.writer is not None:
            # a beam that hit nothing reads the range limit on the bench; in the log it is +inf, the
            # no-return of ROS's REP 117, which Foxglove draws as no point
            r = readings.astype(float)
            r[r >= bench.config.lidar.max_range] = math.inf
            self._scans_buf.append((t, r, half, gap))

    def on_setpoint(self, bench: Bench, t: float, uav: int, msg: Any) -> None:
        if self.failed is None and self.writer is not None:
            self._sp_buf.append((t, uav, msg))  # a pymavlink message is not changed after sending

    def on_events(self, bench: Bench, events: list) -> None:
        pos = bench.sim.positions()
        for e in events:
            if e.kind in ("uav_uav", "uav_obstacle"):  # a marker where it happened, kept to the end
                x, y, z = (float(v) for v in pos[e.uav])
                self._n_collisions += 1
                colour = Color(r=1.0, g=0.5, b=0.0, a=0.6) if e.kind == "uav_uav" else \
                    Color(r=0.9, g=0.1, b=0.1, a=0.6)
                ent = SceneEntity(
                    id=f"collision{self._n_collisions}", frame_id="world", timestamp=timestamp(e.time),
                    spheres=[SpherePrimitive(pose=pose(x, y, z), size=Vector3(x=1.2, y=1.2, z=1.2),
                                             color=colour)],
                    texts=[TextPrimitive(pose=pose(x, y, z + 0.8), billboard=True, font_size=14,
                                         scale_invariant=True, color=colour,
                                         text=f"{e.kind} uav{e.uav}-{e.other} t={e.time:.2f}s")])
                self._guard(lambda ent=ent, t=e.time: self.collisions.log(SceneUpdate(entities=[ent]),
                                                                           log_time=_ns(t)))
        for e in events:
            self._guard(
                lambda e=e: self.events.log(
                    {"time": e.time, "kind": e.kind, "uav": e.uav, "other": e.other, "distance": e.distance},
                    log_time=_ns(e.time),
                )
            )

    def finish(self, bench: Bench, metrics: dict[str, Any]) -> None:
        self.flush()
        clean = json.loads(json.dumps(metrics, default=float).replace("NaN", "null"))
        self._guard(lambda: self.metrics.log({"metrics": clean}, log_time=_ns(bench.time)))
        self.close()

    def close(self) -> None:
        self.flush()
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
            self._fail(exc)

    def _fail(self, exc: OSError) -> None:
        self.failed = f"{self.path}: logging stopped ({exc.strerror or exc}); results are kept"
        log.error(self.failed)

