"""A trial as a Rerun recording with a blueprint that opens on a useful layout.

Entities (one timeline, `sim_time`, which the blueprint selects; no wall-clock `log_time`):
`world/obstacles/*` and `world/dynamic{k}` (extruded footprints), `world/goals`, `world/uav{i}` (its
transform and its labelled hull), `world/lidar/uav{i}` (LiDAR hits, world frame),
`world/collisions` (every eq. 9 event so far), `world/trajectories/uav{i}` (the path flown so far,
coloured by time: it grows with the time cursor); `plots/uav{i}/speed` and `.../speed_setpoint`,
`plots/uav{i}/altitude`, `plots/uav{i}/motors` (four series, m0..m3). The state is sent in chunks
of at most one simulated second (CHUNK_S), so a live viewer follows the trial as it flies. Modes:
`save` (write `.rrd`, headless), `connect` (stream to a viewer's gRPC proxy at `url`, which eval starts
once for all its workers: `record/viewer.py`), and, for a single process, `spawn` (a live viewer) and
`serve` (gRPC + web viewer in a browser). A viewer that goes away mid-trial (`connect`) is reported once,
and the rest of the trial is saved to the trial's `.rrd` file instead (with its scene and blueprint).
"""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Any
from urllib.parse import urlsplit

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from numba import njit

from cacda_bench.model.geometry import Circle
from cacda_bench.record.viewer import answers
from cacda_bench.sensors.lidar import DECIMATION, beam_angles
from cacda_bench.sim.bench import Bench, BenchListener

HULL = (0.47, 0.47, 0.11)  # m, iris collision box
CHUNK_S = 1.0  # s of simulated time per chunk sent


def plot_views(n: int) -> list[tuple[str, str, list[str]]]:
    """The blueprint's time-series views: (name, origin, the entities it shows; none: the origin's)."""
    return [
        ("speed vs setpoint", "/plots",
         [f"/plots/uav{i}/{k}" for i in range(n) for k in ("speed", "speed_setpoint")]),
        ("altitude", "/plots", [f"/plots/uav{i}/altitude" for i in range(n)]),
        ("uav0 motor commands", "/plots/uav0/motors", []),
    ]


def blueprint(n: int) -> rrb.Blueprint:
    plots = [rrb.TimeSeriesView(origin=origin, contents=contents, name=name) if contents
             else rrb.TimeSeriesView(origin=origin, name=name) for name, origin, contents in plot_views(n)]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="/world", name="scene"), rrb.Vertical(*plots), column_shares=[3, 2]
        ),
        rrb.TimePanel(timeline="sim_time"),
        collapse_panels=True,
    )


def on_10hz(t: np.ndarray) -> np.ndarray:
    """Which of the times `t` (s) fall on the 10 Hz grid of the paths."""
    return np.abs(t * 10.0 - np.round(t * 10.0)) < 1e-6


def log_stretch(rec: rr.RecordingStream, uav: int, k: int, t: np.ndarray, xyz: np.ndarray, before: Any,
                t_scale: float) -> None:
    """Stretch k of a UAV's path: the points `xyz` at times `t`, joined to the last point before
    (`before`, empty for the first), as its own entity `world/trajectories/uav{uav}/{k}` logged at its
    last time, so a viewer's cursor shows the path flown up to where it stands; coloured from blue
    (t = 0) to red (t_scale)."""
    strip = np.vstack([np.asarray(before, dtype=float).reshape(-1, 3), xyz])
    if len(strip) < 2:
        return
    f = np.clip(t / t_scale, 0.0, 1.0)
    colors = np.c_[255 * f, 80 + 0 * f, 255 * (1 - f)].astype(np.uint8)
    segs = np.stack([strip[:-1], strip[1:]], axis=1)
    rec.set_time("sim_time", duration=float(t[-1]))
    rec.log(f"world/trajectories/uav{uav}/{k}", rr.LineStrips3D(segs, colors=colors[-len(segs):], radii=0.03))


def prism_mesh(shape: Any, height: float, segments: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and triangles (T, 3) of a footprint extruded from 0 to height."""
    if isinstance(shape, Circle):
        a = np.linspace(0, 2 * math.pi, segments, endpoint=False)
        v2 = np.stack(
            [shape.center[0] + shape.radius * np.cos(a), shape.center[1] + shape.radius * np.sin(a)], 1
        )
    else:
        v2 = np.asarray(shape.vertices, dtype=float)
    n = len(v2)
    verts = np.concatenate([np.c_[v2, np.zeros(n)], np.c_[v2, np.full(n, height)]])
    tris = []
    for a_ in range(n):
        b = (a_ + 1) % n
        tris += [(a_, b, n + b), (a_, n + b, n + a_)]
    for a_ in range(1, n - 1):
        tris += [(n, n + a_, n + a_ + 1), (0, a_ + 1, a_)]
    return verts, np.array(tris)


@njit(cache=True)
def _hit_points(read: np.ndarray, pose: np.ndarray, dirs: np.ndarray, max_range: float,
                out: np.ndarray) -> None:
    """Hits of readings (S, n, B) from poses (S, n, [x, y, z, yaw]) into out, UAV-major, then
    scan, then beam: the reading along the beam, rotated by the yaw."""
    k = 0
    for i in range(read.shape[1]):
        for s in range(read.shape[0]):
            c, sn = np.cos(pose[s, i, 3]), np.sin(pose[s, i, 3])
            for b in range(read.shape[2]):
                r = read[s, i, b]
                if r < max_range:
                    dx, dy = dirs[b, 0] * r, dirs[b, 1] * r
                    out[k, 0] = pose[s, i, 0] + c * dx - sn * dy
                    out[k, 1] = pose[s, i, 1] + sn * dx + c * dy
                    out[k, 2] = pose[s, i, 2]
                    k += 1


class RerunSink(BenchListener):
    def __init__(
        self, path: Path | None, mode: str = "save", recording_id: str = "trial", full_scans: bool = False,
        chunk_s: float = CHUNK_S, url: str | None = None,
    ):
        self.rec = rr.RecordingStream("cacda_bench", recording_id=recording_id)
        self.rec.set_log_time_enabled(False)  # sim_time is the one timeline
        self.full_scans = full_scans
        self.chunk_s = chunk_s
        self._sent_to = 0.0  # sim time up to which the buffers were sent
        self._path: list[list[np.ndarray]] = []  # per UAV, the last point of its path sent
        self._path_t: list[float] = []  # the end time of each stretch sent
        self._collisions: list[tuple[float, ...]] = []
        self._t: list[float] = []
        self._qpos: list[np.ndarray] = []  # the state at each monitor tick; read out at `finish`
        self._qvel: list[np.ndarray] = []
        self._motors: list[np.ndarray] = []
        self._sim: Any = None
        self._sp: dict[int, list[tuple[float, float]]] = {}
        self._scan_t: list[float] = []
        self._scan_read: list[np.ndarray] = []  # (n, beams) readings of each logged scan
        self._scan_qpos: list[np.ndarray] = []  # qpos at that scan
        self.mode = mode
        self.path = path
        self.url = url
        self.lost: str | None = None  # why the viewer was lost (connect), if it was
        if mode == "save":
            assert path is not None
            self.rec.save(str(path))
        elif mode == "connect":
            assert url is not None
            self.rec.connect_grpc(url)
        elif mode == "spawn":
            self.rec.spawn()
        elif mode == "serve":
            url = self.rec.serve_grpc()
            rr.serve_web_viewer(connect_to=url)
        else:
            raise ValueError(f"rerun mode {mode!r}")

    def _time(self, t: float) -> None:
        self.rec.set_time("sim_time", duration=t)

    def on_start(self, bench: Bench) -> None:
        self._path = [[] for _ in range(bench.n)]
        ang = beam_angles()
        self._dirs = np.stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)], 1)
        self._log_static(bench)
        self._check_viewer(bench)

    def _check_viewer(self, bench: Bench) -> None:
        """In `connect` mode: if the viewer no longer answers or takes the data, say so once and save
        the rest of the trial to its `.rrd` file."""
        if self.mode != "connect" or self.lost is not None:
            return
        u = urlsplit(self.url or "")
        up = answers(u.hostname or "127.0.0.1", u.port or 9876, timeout=1.0)
        why = None if up else "it no longer answers"
        if why is None:
            try:
                self.rec.flush(timeout_sec=5.0)
            except RuntimeError as exc:
                why = str(exc)
        if why is None:
            return
        self.lost = why
        where = f"; the rest of the trial goes to {self.path}" if self.path is not None else ""
        logging.getLogger(__name__).error("rerun: lost the viewer at %s (%s)%s", self.url, why, where)
        if self.path is not None:
            self.rec.save(str(self.path))
            self._log_static(bench)

    def _log_static(self, bench: Bench) -> None:
        self.rec.send_blueprint(blueprint(bench.n))
        self._time(0.0)
        scene = bench.scene
        prisms = [(f"world/obstacles/{k}", o.shape, o.height, 0.25) for k, o in enumerate(scene.obstacles)]
        prisms += [(f"world/dynamic{k}/body", d.shape, d.height, 0.95)
                   for k, d in enumerate(scene.dynamic_obstacles)]
        for path, shape, height, grey in prisms:  # static obstacles dark, moving ones light (posed below)
            v, tr = prism_mesh(shape, height)
            self.rec.log(path, rr.Mesh3D(vertex_positions=v, triangle_indices=tr, albedo_factor=[grey] * 3),
                         static=True)
        goals = np.c_[bench.goals, np.full(bench.n, bench.scene.altitude)]
        self.rec.log(
            "world/goals",
            rr.Points3D(
                goals, radii=0.15, colors=[30, 200, 60], labels=[f"goal {i}" for i in range(bench.n)]
            ),
            static=True,
        )
        for i in range(bench.n):
            self.rec.log(
                f"world/uav{i}/hull",
                rr.Boxes3D(half_sizes=[[h / 2 for h in HULL]], colors=[[60, 120, 230]], labels=[f"uav{i}"],
                           show_labels=True),
                static=True,
            )

    def on_monitor(self, bench: Bench, t: float) -> None:
        """Buffered: poses and time series go out as columns (one call per entity) every CHUNK_S."""
        sim = bench.sim
        self._sim = sim
        self._t.append(t)
        self._qpos.append(sim.data.qpos.copy())
        self._qvel.append(sim.data.qvel.copy())
        self._motors.append(sim.state().motors.copy())
        if t - self._sent_to >= self.chunk_s - 1e-9:
            self._flush_columns(bench)
            self._sent_to = t
            self._check_viewer(bench)

    def on_setpoint(self, bench: Bench, t: float, uav: int, msg: Any) -> None:
        self._sp.setdefault(uav, []).append((t, math.hypot(msg.vx, msg.vy)))

    def on_scan(self, bench: Bench, t: float, readings: np.ndarray) -> None:
        if self.full_scans:
            self._keep_scan(bench, t, readings)

    def on_policy_scan(self, bench: Bench, t: float, readings: np.ndarray) -> None:
        if not self.full_scans:
            self._keep_scan(bench, t, readings)

    def _keep_scan(self, bench: Bench, t: float, readings: np.ndarray) -> None:
        """Buffered: the readings and poses now; the hits of every scan go out at `finish` as one
        partitioned column per UAV (`_scan_hits`)."""
        sim = bench.sim
        self._scan_t.append(t)
        self._scan_read.append(readings.copy())
        self._sim = sim
        self._scan_qpos.append(sim.data.qpos.copy())

    def scan_poses(self) -> np.ndarray:
        """(S, n, 4): x, y, z, yaw of every UAV at each kept scan."""
        sim = self._sim
        Q = np.asarray(self._scan_qpos)
        q = Q[:, sim.quat_idx]
        w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
        yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        return np.concatenate([Q[:, sim.pos_idx], yaw[..., None]], axis=2)

    def _scan_hits(self, max_range: float) -> list[tuple[np.ndarray, list[int]]]:
        """Per UAV: world-frame hit points over every kept scan, and the count per scan."""
        read = np.asarray(self._scan_read, dtype=np.float32)  # (S, n, B)
        pose = self.scan_poses()  # (S, n, 4)
        dirs = self._dirs if read.shape[2] == len(self._dirs) else self._dirs[DECIMATION]
        counts = (read < max_range).sum(axis=2).T  # (n, S)
        pts = np.empty((int(counts.sum()), 3))
        _hit_points(read, pose, np.ascontiguousarray(dirs[:, :2]), max_range, pts)
        ends = np.cumsum(counts.sum(axis=1))
        return [(pts[e - int(counts[i].sum()):e], counts[i].tolist()) for i, e in enumerate(ends)]

    def _flush_columns(self, bench: Bench) -> None:
        """Send what is buffered (the state since the last chunk, and the scans), then empty the buffers."""
        self._send_scans(bench)
        if self._t:
            self._send_state(bench)
        for buf in (self._t, self._qpos, self._qvel, self._motors, self._scan_t, self._scan_read,
                    self._scan_qpos):
            buf.clear()
        self._sp.clear()

    def _send_scans(self, bench: Bench) -> None:
        hits = self._scan_hits(bench.config.lidar.max_range) if self._scan_t else []
        for i, (pts, lengths) in enumerate(hits):
            self.rec.send_columns(
                f"world/lidar/uav{i}",
                indexes=[rr.TimeColumn("sim_time", duration=np.asarray(self._scan_t))],
                columns=rr.Points3D.columns(positions=pts).partition(lengths=lengths),
            )

    def _send_state(self, bench: Bench) -> None:
        t = np.asarray(self._t)
        idx = [rr.TimeColumn("sim_time", duration=t)]
        sim = self._sim
        Q, V = np.asarray(self._qpos), np.asarray(self._qvel)
        pos, quat = Q[:, sim.pos_idx], Q[:, sim.quat_idx]
        vel, motors = V[:, sim.vel_idx][..., :2], np.asarray(self._motors)
        for i in range(bench.n):
            xyzw = np.c_[quat[:, i, 1:], quat[:, i, 0]]
            self.rec.send_columns(
                f"world/uav{i}",
                indexes=idx,
                columns=rr.Transform3D.columns(translation=pos[:, i], quaternion=xyzw),
            )
            self.rec.send_columns(
                f"plots/uav{i}/speed",
                indexes=idx,
                columns=rr.Scalars.columns(scalars=np.hypot(vel[:, i, 0], vel[:, i, 1])),
            )
            self.rec.send_columns(
                f"plots/uav{i}/altitude", indexes=idx, columns=rr.Scalars.columns(scalars=pos[:, i, 2])
            )
            self.rec.send_columns(  # one entity, a series per motor (m0..m3)
                f"plots/uav{i}/motors", indexes=idx, columns=rr.Scalars.columns(scalars=motors[:, i])
            )
            if i in self._sp:
                sp = np.asarray(self._sp[i])
                self.rec.send_columns(
                    f"plots/uav{i}/speed_setpoint",
                    indexes=[rr.TimeColumn("sim_time", duration=sp[:, 0])],
                    columns=rr.Scalars.columns(scalars=sp[:, 1]),
                )
        starts = np.array([d.start for d in bench.scene.dynamic_obstacles], dtype=float).reshape(-1, 2)
        dyn = starts[None] + Q[:, sim.dyn_qadr[:, None] + np.arange(2)]
        for k in range(dyn.shape[1] if dyn.ndim == 3 else 0):
            tr = np.c_[dyn[:, k], np.zeros(len(dyn))]
            self.rec.send_columns(
                f"world/dynamic{k}", indexes=idx, columns=rr.Transform3D.columns(translation=tr)
            )
        self._grow_paths(bench, t, pos)

    def _grow_paths(self, bench: Bench, t: np.ndarray, pos: np.ndarray) -> None:
        """Each UAV's path grows by this chunk's stretch (10 Hz, joined to the stretch before)."""
        keep = np.flatnonzero(on_10hz(t))
        if not len(keep):
            return
        k = len(self._path_t)
        self._path_t.append(float(t[-1]))
        for i in range(bench.n):
            log_stretch(self.rec, i, k, t[keep], pos[keep, i], self._path[i][-1:], bench.scene.time_limit)
            self._path[i] = [pos[keep[-1], i]]

    def on_events(self, bench: Bench, events: list) -> None:
        pts = [
            (*bench.sim.positions()[e.uav, :2], bench.scene.altitude)
            for e in events
            if e.kind in ("uav_uav", "uav_obstacle")
        ]
        if pts:  # every collision so far, so none replaces another
            self._collisions.extend(pts)
            self._time(events[0].time)
            labels = [f"{k + 1}" for k in range(len(self._collisions))]
            self.rec.log("world/collisions",
                         rr.Points3D(self._collisions, radii=0.6, colors=[255, 140, 0], labels=labels))

    def finish(self, bench: Bench, metrics: dict[str, Any] | None = None) -> None:
        self._flush_columns(bench)
        self._check_viewer(bench)
        try:
            self.rec.flush()
        except RuntimeError as exc:  # the viewer went in the last second: nothing to save it to now
            logging.getLogger(__name__).error("rerun: lost the viewer at %s (%s)", self.url, exc)
        self.rec.disconnect()
