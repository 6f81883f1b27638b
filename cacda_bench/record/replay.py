"""MCAP -> Rerun: re-log a recorded trial through the same entity layout as the live Rerun sink,
so both logs show the same flight."""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
from mcap.decoder import DecoderFactory as McapDecoderFactory
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap_protobuf.decoder import DecoderFactory
from mcap_ros1.decoder import DecoderFactory as Ros1DecoderFactory

from cacda_bench.errors import UserInputError
from cacda_bench.record import topics
from cacda_bench.record.rerun_sink import HULL, blueprint, log_stretch, on_10hz

MCAP_MAGIC = b"\x89MCAP0\r\n"


class JsonDecoderFactory(McapDecoderFactory):
    def decoder_for(self, message_encoding: str, schema: Any) -> Any:
        return json.loads if message_encoding == "json" else None


def _messages(path: Path) -> Any:
    with open(path, "rb") as f:
        factories = [DecoderFactory(), Ros1DecoderFactory(), JsonDecoderFactory()]
        reader = make_reader(f, decoder_factories=factories)
        yield from reader.iter_decoded_messages(log_time_order=True)


def replay(mcap_path: Path, rrd_path: Path) -> dict[str, int]:
    """Write `rrd_path` from `mcap_path`; returns message counts per topic. The recording is written
    beside `rrd_path` and takes its name only once complete: a refused or failed replay leaves whatever
    was there, and the MCAP itself is never the output."""
    try:
        head = mcap_path.read_bytes()[:8]
    except OSError as exc:
        raise UserInputError(f"{mcap_path}: cannot read ({exc.strerror})") from None
    if head != MCAP_MAGIC:
        raise UserInputError(f"{mcap_path}: not an MCAP file (no MCAP magic bytes)")
    if rrd_path.resolve() == mcap_path.resolve():
        raise UserInputError(f"{rrd_path}: is the MCAP being replayed; give the recording another name "
                             "(--out)")
    if rrd_path.is_dir():
        raise UserInputError(f"{rrd_path}: is a folder; give the recording a file name (--out)")
    try:
        fd, part = tempfile.mkstemp(prefix=f".{rrd_path.name}.", suffix=".part", dir=rrd_path.parent)
    except OSError as exc:
        raise UserInputError(f"{rrd_path}: cannot write ({exc.strerror})") from None
    os.close(fd)
    rec = rr.RecordingStream("cacda_bench", recording_id=f"replay:{mcap_path.name}")
    try:
        try:
            counts = _replay(rec, mcap_path, part)
            rec.flush()
        finally:
            rec.disconnect()  # the file closed, complete or not
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(part, 0o666 & ~umask)  # as an ordinary new file (mkstemp's is private)
        os.replace(part, rrd_path)
    finally:
        Path(part).unlink(missing_ok=True)  # gone already once it has taken its name
    return counts


def _replay(rec: rr.RecordingStream, mcap_path: Path, rrd_path: str) -> dict[str, int]:
    rec.set_log_time_enabled(False)  # sim_time is the one timeline, as in the sink's recordings
    hits: list[Any] = []
    rec.save(rrd_path)
    counts: dict[str, int] = {}
    poses: dict[str, tuple[np.ndarray, float]] = {}
    uavs: set[int] = set()
    track: dict[str, list[tuple[float, float, float, float]]] = {}
    try:
        for _schema, channel, message, decoded in _messages(mcap_path):
            topic = channel.topic
            counts[topic] = counts.get(topic, 0) + 1
            t = message.log_time / 1e9
            rec.set_time("sim_time", duration=t)
            if topic == topics.TF:
                for one in decoded.transforms:
                    _log_tf(rec, one, t, poses, track, uavs)
            elif topic.endswith("/scan"):
                name = topic.split("/")[1]
                if name not in poses:
                    continue
                p, yaw = poses[name]
                r = np.asarray(decoded.ranges)
                ang = np.linspace(decoded.start_angle, decoded.end_angle, len(r)) + yaw
                hit = r < np.max(r) - 1e-6 if len(r) else r > 0
                pts = np.c_[
                    p[0] + r[hit] * np.cos(ang[hit]),
                    p[1] + r[hit] * np.sin(ang[hit]),
                    np.full(int(hit.sum()), p[2]),
                ]
                rec.log(f"world/lidar/{name}", rr.Points3D(pts, radii=0.02, colors=[230, 60, 60]))
            elif "/px4/local_position" in topic:
                d = decoded
                name = topic.split("/")[1]
                rec.log(f"plots/{name}/altitude", rr.Scalars(-d.z))
                rec.log(f"plots/{name}/speed", rr.Scalars(math.hypot(d.vx, d.vy)))
            elif "/px4/actuator_motors" in topic:
                d = decoded
                name = topic.split("/")[1]
                rec.log(f"plots/{name}/motors", rr.Scalars([d.m0, d.m1, d.m2, d.m3]))
            elif topic.endswith("/offboard/setpoint"):
                d = decoded
                rec.log(
                    f"plots/{topic.split('/')[1]}/speed_setpoint", rr.Scalars(math.hypot(d["vx"], d["vy"]))
                )
            elif topic == topics.EVENTS:
                d = decoded
                p = poses.get(f"uav{int(d['uav'])}", (np.zeros(3), 0.0))[0]
                if d["kind"] in ("uav_uav", "uav_obstacle"):  # every collision so far, as the sink
                    hits.append(p)
                    rec.log("world/collisions", rr.Points3D(hits, radii=0.6, colors=[255, 140, 0],
                                                            labels=[f"{k + 1}" for k in range(len(hits))]))
            elif topic == topics.SCENE:
                _log_scene(rec, decoded)
    except McapError as exc:
        raise UserInputError(f"{mcap_path}: unreadable MCAP ({exc})") from None
    if topics.TF not in counts:
        raise UserInputError(f"{mcap_path}: an MCAP file, but not a cacda_bench recording (no {topics.TF})")
    for child, rows in track.items():  # the paths in the sink's one-second stretches
        if not child.startswith("uav") or len(rows) < 2:
            continue
        a = np.asarray(rows)
        a = a[on_10hz(a[:, 0])]
        chunk = np.maximum(np.ceil(a[:, 0] - 1e-6) - 1, 0).astype(int)
        before: Any = []
        for k, c in enumerate(np.unique(chunk)):
            part = a[chunk == c]
            log_stretch(rec, int(child[3:]), k, part[:, 0], part[:, 1:], before, max(float(a[-1, 0]), 1e-9))
            before = part[-1:, 1:]
    rec.send_blueprint(blueprint(max(len(uavs), 1)))
    return counts


def _log_tf(rec: rr.RecordingStream, tf: Any, t: float, poses: dict, track: dict, uavs: set) -> None:
    tr, q = tf.translation, tf.rotation
    child = tf.child_frame_id
    rec.log(
        f"world/{child}",
        rr.Transform3D(translation=[tr.x, tr.y, tr.z], quaternion=rr.Quaternion(xyzw=[q.x, q.y, q.z, q.w])),
    )
    yaw = math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))
    poses[child] = (np.array([tr.x, tr.y, tr.z]), yaw)
    track.setdefault(child, []).append((t, tr.x, tr.y, tr.z))
    if child.startswith("uav") and int(child[3:]) not in uavs:
        uavs.add(int(child[3:]))
        rec.log(
            f"world/{child}/hull",
            rr.Boxes3D(half_sizes=[[h / 2 for h in HULL]], colors=[[60, 120, 230]]),
            static=True,
        )


def _log_scene(rec: rr.RecordingStream, scene: Any) -> None:
    goals = []
    for e in scene.entities:
        if e.frame_locked and e.id.startswith("uav"):  # the UAVs' bodies: their hulls come with the TF
            continue
        for c in e.cylinders:
            a = np.linspace(0, 2 * math.pi, 24, endpoint=False)
            r, h = c.size.x / 2, c.size.z
            v2 = np.c_[c.pose.position.x + r * np.cos(a), c.pose.position.y + r * np.sin(a)]
            n = len(v2)
            verts = np.r_[np.c_[v2, np.zeros(n)], np.c_[v2, np.full(n, h)]]
            tris = [(k, (k + 1) % n, n + (k + 1) % n) for k in range(n)] + [
                (k, n + (k + 1) % n, n + k) for k in range(n)
            ]
            path = (
                f"world/{e.id}/body"
                if e.frame_id != "world"
                else f"world/obstacles/{e.id.removeprefix('obstacle')}"
            )
            rec.log(path, rr.Mesh3D(vertex_positions=verts, triangle_indices=tris), static=True)
        for t in e.triangles:
            pts = np.array([[p.x, p.y, p.z] for p in t.points])
            rec.log(
                f"world/obstacles/{e.id.removeprefix('obstacle')}",
                rr.Mesh3D(vertex_positions=pts, triangle_indices=np.arange(len(pts)).reshape(-1, 3)),
                static=True,
            )
        for s in e.spheres:
            goals.append([s.pose.position.x, s.pose.position.y, s.pose.position.z])
    if goals:
        rec.log("world/goals", rr.Points3D(goals, radii=0.15, colors=[30, 200, 60]), static=True)
