"""A trial as a Rerun recording with a blueprint that opens on a useful layout.

Entities (timeline `sim_time`): `world/obstacles/*` and `world/dynamic{k}` (extruded footprints),
`world/goals`, `world/uav{i}` (its transform and hull), `world/lidar/uav{i}` (LiDAR hits, world
frame), `world/collisions` (eq. 9 events), `world/trajectories/uav{i}` (the flown path coloured
by time, at the end); `plots/uav{i}/speed` and `.../speed_setpoint`, `plots/uav{i}/altitude`,
`plots/uav{i}/motors` (four series, m0..m3). Modes: `save` (write `.rrd`, headless), `spawn` (a
live viewer), `serve` (gRPC + web viewer in a browser).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import rerun as rr
import rerun.blueprint as rrb
from numba import njit

from cacda_bench.model.geometry import Circle
from cacda_bench.px4 import layout
from cacda_bench.sensors.lidar import DECIMATION, beam_angles
from cacda_bench.sim.bench import Bench, BenchListener

HULL = (0.47, 0.47, 0.11)  # m, iris collision box


def blueprint(n: int) -> rrb.Blueprint:
    plots = [
        rrb.TimeSeriesView(
            origin="/plots",
            contents=[f"/plots/uav{i}/speed*/**" for i in range(n)]
            + [f"/plots/uav{i}/speed*" for i in range(n)],
            name="speed vs setpoint",
        ),
        rrb.TimeSeriesView(
            origin="/plots", contents=[f"/plots/uav{i}/altitude" for i in range(n)], name="altitude"
        ),
        rrb.TimeSeriesView(origin="/plots/uav0/motors", name="uav0 motor commands"),
    ]
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Spatial3DView(origin="/world", name="scene"), rrb.Vertical(*plots), column_shares=[3, 2]
        ),
        collapse_panels=True,
    )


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
        self, path: Path | None, mode: str = "save", recording_id: str = "trial", full_scans: bool = False
    ):
        self.rec = rr.RecordingStream("cacda_bench", recording_id=recording_id)
        self.full_scans = full_scans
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
        if mode == "save":
            assert path is not None
            self.rec.save(str(path))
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
                rr.Boxes3D(half_sizes=[[h / 2 for h in HULL]], colors=[[60, 120, 230]]),
                static=True,
            )
        ang = beam_angles()
        self._dirs = np.stack([np.cos(ang), np.sin(ang), np.zeros_like(ang)], 1)

    def on_monitor(self, bench: Bench, t: float) -> None:
        """Buffered: poses and time series go out as columns at `finish` (one call per entity)."""
        sim = bench.sim
        self._sim = sim
        self._t.append(t)
        self._qpos.append(sim.data.qpos.copy())
        self._qvel.append(sim.data.qvel.copy())
        self._motors.append(sim.X[:, layout.X_U : layout.X_U + 4].copy())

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
        q = Q[:, sim._quat_idx]
        w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
        yaw = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
        return np.concatenate([Q[:, sim._pos_idx], yaw[..., None]], axis=2)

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
        if not self._t:
            return
        t = np.asarray(self._t)
        idx = [rr.TimeColumn("sim_time", duration=t)]
        sim = self._sim
        Q, V = np.asarray(self._qpos), np.asarray(self._qvel)
        pos, quat = Q[:, sim._pos_idx], Q[:, sim._quat_idx]
        vel, motors = V[:, sim._vel_idx][..., :2], np.asarray(self._motors)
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
        hits = self._scan_hits(bench.config.lidar.max_range) if self._scan_t else []
        for i, (pts, lengths) in enumerate(hits):
            self.rec.send_columns(
                f"world/lidar/uav{i}",
                indexes=[rr.TimeColumn("sim_time", duration=np.asarray(self._scan_t))],
                columns=rr.Points3D.columns(positions=pts).partition(lengths=lengths),
            )
        starts = np.array([d.start for d in bench.scene.dynamic_obstacles], dtype=float).reshape(-1, 2)
        dyn = starts[None] + Q[:, sim.dyn_qadr[:, None] + np.arange(2)]
        for k in range(dyn.shape[1] if dyn.ndim == 3 else 0):
            tr = np.c_[dyn[:, k], np.zeros(len(dyn))]
            self.rec.send_columns(
                f"world/dynamic{k}", indexes=idx, columns=rr.Transform3D.columns(translation=tr)
            )

    def on_events(self, bench: Bench, events: list) -> None:
        pts = [
            (*bench.sim.positions()[e.uav, :2], bench.scene.altitude)
            for e in events
            if e.kind in ("uav_uav", "uav_obstacle")
        ]
        if pts:
            self._time(events[0].time)
            self.rec.log("world/collisions", rr.Points3D(pts, radii=0.6, colors=[255, 140, 0]))

    def finish(self, bench: Bench) -> None:
        self._flush_columns(bench)
        times, tracks = bench.tracks()
        step = max(1, round(bench.config.monitor_hz / 10.0))  # the paths at 10 Hz
        times, tracks = times[::step], tracks[::step]
        tmax = max(float(times[-1]), 1e-9) if len(times) else 1.0
        for i in range(bench.n):
            strip = tracks[:, i]  # as flown, altitude included
            f = times / tmax
            colors = np.c_[255 * f, 80 + 0 * f, 255 * (1 - f)].astype(np.uint8)
            segs = np.stack([strip[:-1], strip[1:]], axis=1)
            self.rec.log(
                f"world/trajectories/uav{i}",
                rr.LineStrips3D(segs, colors=colors[:-1], radii=0.03),
                static=True,
            )
        self.rec.flush()
        self.rec.disconnect()
