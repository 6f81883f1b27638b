"""MCAP and Rerun logs read back: schemas, counts, poses, entities; replay; crash safety."""

from __future__ import annotations

import json
import math
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("foxglove")
rr = pytest.importorskip("rerun")

from mcap.reader import make_reader  # noqa: E402
from mcap.stream_reader import StreamReader  # noqa: E402
from mcap_protobuf.decoder import DecoderFactory  # noqa: E402
from mcap_ros1.decoder import DecoderFactory as Ros1DecoderFactory  # noqa: E402

from cacda_bench.errors import UserInputError  # noqa: E402
from cacda_bench.record import topics  # noqa: E402
from cacda_bench.record.mcap_sink import McapSink  # noqa: E402
from cacda_bench.record.replay import JsonDecoderFactory, replay  # noqa: E402
from cacda_bench.record.rerun_sink import RerunSink  # noqa: E402
from cacda_bench.sim.bench import Bench, BenchConfig, BenchListener  # noqa: E402

SECONDS = 3.0


@pytest.fixture(scope="module")
def logged(tmp_path_factory: pytest.TempPathFactory) -> tuple[Bench, Path, Path]:
    d = tmp_path_factory.mktemp("logs")
    b = Bench("scene2", BenchConfig(full_scan_rate=True))
    mc, rs = McapSink(d / "t.mcap", full_scans=True), RerunSink(d / "t.rrd", full_scans=True)
    b.listeners += [mc, rs]
    b.reset(0)
    for _ in range(round(SECONDS / 0.1)):
        b.step(np.tile([0.8, 0.3], (6, 1)))
    mc.finish(b, {"anc": 0})
    rs.finish(b, {})
    return b, d / "t.mcap", d / "t.rrd"


def _json_ok(value: dict, schema: dict) -> bool:
    kinds = {"number": (int, float), "string": str, "object": dict}
    return all(k in value for k in schema.get("required", [])) and all(
        isinstance(value[k], kinds[p["type"]]) for k, p in schema["properties"].items() if k in value
    )


def test_every_channel_decodes_against_its_schema(logged) -> None:
    _, mcap, _ = logged
    with open(mcap, "rb") as f:
        r = make_reader(f, decoder_factories=[DecoderFactory(), Ros1DecoderFactory(), JsonDecoderFactory()])
        summary = r.get_summary()
        encodings = {
            (summary.schemas[c.schema_id].encoding, c.message_encoding) for c in summary.channels.values()
        }
        assert encodings == {("protobuf", "protobuf"), ("jsonschema", "json"), ("ros1msg", "ros1")}
        for schema, channel, msg, decoded in r.iter_decoded_messages():
            if channel.message_encoding == "json":
                assert _json_ok(decoded, json.loads(schema.data)), channel.topic
            elif channel.message_encoding == "ros1":
                fields = [ln.split()[1] for ln in schema.data.decode().splitlines()
                          if ln and not ln.startswith("#")]
                assert fields[0] == "timestamp" and decoded.timestamp == round(msg.log_time / 1e3)
                assert all(np.isfinite(getattr(decoded, k)) for k in fields[1:]), channel.topic
                assert len(msg.data) == 8 + 4 * (len(fields) - 1)  # packed, no padding
            else:
                assert schema.name.startswith("foxglove."), schema.name
    names = {summary.schemas[c.schema_id].name for c in summary.channels.values()}
    assert {"foxglove.FrameTransforms", "foxglove.LaserScan", "foxglove.SceneUpdate"} <= names


def _scene_updates(mcap: Path, topic: str) -> list[tuple[float, object]]:
    with open(mcap, "rb") as f:
        return [(msg.log_time / 1e9, dec) for _s, _c, msg, dec in
                make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(topics=[topic])]


def test_uav_bodies_ride_their_frames_and_paths_grow_second_by_second(logged) -> None:
    b, mcap, _ = logged
    (_, scene), = _scene_updates(mcap, topics.SCENE)
    bodies = {e.id: e for e in scene.entities if e.id.startswith("uav")}
    assert set(bodies) == {f"uav{i}" for i in range(b.n)}
    assert all(e.frame_id == e.id and e.frame_locked and e.texts[0].text == e.id for e in bodies.values())
    assert all(e.frame_locked for e in scene.entities if e.id.startswith("dynamic"))
    pieces = _scene_updates(mcap, topics.PATHS)
    assert len(pieces) == math.ceil(SECONDS)  # one piece per second of flight
    times, tracks = b.tracks()
    seen: dict[str, list] = {}
    for t, upd in pieces:
        for e in upd.entities:
            uav, k = e.id.removeprefix("path").split("/")
            pts = e.lines[0].points
            assert e.timestamp.seconds + e.timestamp.nanos / 1e9 == pytest.approx(t)
            last = tracks[np.searchsorted(times, t - 1e-9), int(uav)]
            assert (pts[-1].x, pts[-1].y, pts[-1].z) == pytest.approx(tuple(last), abs=1e-9)  # ends at t
            if seen.get(uav):
                prev = seen[uav][-1].lines[0].points[-1]
                assert (pts[0].x, pts[0].y) == (prev.x, prev.y)  # joined to the previous piece
            seen.setdefault(uav, []).append(e)
    assert all(len({e.id for e in v}) == len(v) for v in seen.values())  # never replaced


@pytest.fixture(scope="module")
def collided(tmp_path_factory: pytest.TempPathFactory) -> tuple[Bench, Path]:
    """Scene 1's six UAVs flown straight at the centre for 8 s: they collide."""
    path = tmp_path_factory.mktemp("collided") / "c.mcap"
    sink = McapSink(path)
    b = _fly("scene1", [sink], 80, (1.0, 0.0))
    sink.finish(b, {})
    return b, path


def test_every_collision_gets_its_own_kept_marker(collided) -> None:
    b, path = collided
    hits = [e for e in b.monitor.events if e.kind in ("uav_uav", "uav_obstacle")]
    assert hits
    markers = [(t, e) for t, upd in _scene_updates(path, topics.COLLISIONS) for e in upd.entities]
    assert len(markers) == len(hits) and len({e.id for _, e in markers}) == len(hits)
    for (t, e), h in zip(markers, hits, strict=True):
        assert t == pytest.approx(h.time) and f"uav{h.uav}" in e.texts[0].text and e.frame_id == "world"


def test_the_foxglove_layout_shows_topics_and_fields_a_recording_has(collided) -> None:
    _, mcap = collided
    layout = json.loads(topics.FOXGLOVE_LAYOUT.read_text())
    with open(mcap, "rb") as f:
        s = make_reader(f).get_summary()
    channels = {c.topic: s.schemas[c.schema_id] for c in s.channels.values()}
    cfg = layout["configById"]
    assert set(_panels(layout["layout"])) == set(cfg)  # every panel placed, none missing a config
    wanted: list[str] = []
    for panel, c in cfg.items():
        if panel.startswith("3D!"):
            assert c["followTf"] == "world"
            wanted += list(c["topics"])
        elif panel.startswith("Plot!"):
            for p in c["paths"]:
                topic, _, field = p["value"].partition(".")
                assert topic in channels, topic
                schema = channels[topic]
                text = schema.data.decode()
                assert (f" {field}" in text) or (f'"{field}"' in text), (topic, field)
        elif panel.startswith("RawMessages!"):
            wanted.append(c["topicPath"])
    assert set(wanted) <= set(channels), set(wanted) - set(channels)


def _panels(node: object) -> list[str]:
    if isinstance(node, str):
        return [node]
    assert isinstance(node, dict)
    return _panels(node["first"]) + _panels(node["second"])


def test_message_counts_equal_rates_times_duration(logged) -> None:
    b, mcap, _ = logged
    with open(mcap, "rb") as f:
        s = make_reader(f).get_summary()
    counts = {s.channels[c].topic: n for c, n in s.statistics.channel_message_counts.items()}
    ticks = round(SECONDS * b.config.monitor_hz) + 1  # t = 0 included
    assert counts[topics.TF] == ticks  # one FrameTransforms per tick, all frames in it
    assert counts[topics.scan(0)] == round(SECONDS / b.config.lidar.scan_period) + 1
    assert counts[topics.setpoint(0)] == round(SECONDS * b.config.timing.offboard_hz)
    for name, rate in topics.ULOG_RATES_HZ.items():
        assert counts[topics.px4(0, name)] == round(SECONDS * rate) + 1, name
    assert counts[topics.SCENE] == 1 and counts[topics.METRICS] == 1


def test_poses_in_the_mcap_equal_the_sims(logged) -> None:
    b, mcap, _ = logged
    times, tracks = b.tracks()
    got = []
    with open(mcap, "rb") as f:
        for _s, ch, msg, dec in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
            topics=[topics.TF]
        ):
            assert len(dec.transforms) == b.n + len(b.scene.dynamic_obstacles)
            tf = next(x for x in dec.transforms if x.child_frame_id == "uav3")
            assert tf.parent_frame_id == "world"
            stamp = tf.timestamp.seconds + tf.timestamp.nanos / 1e9
            assert stamp == pytest.approx(msg.log_time / 1e9, abs=1e-9)
            got.append((msg.log_time / 1e9, tf.translation.x, tf.translation.y, tf.translation.z,
                        tf.rotation.w, tf.rotation.x, tf.rotation.y, tf.rotation.z))
    got = np.array(got)
    assert got[:, 0] == pytest.approx(times, abs=1e-9)
    assert np.array_equal(got[:, 1:4], tracks[:, 3])
    q = b.sim.data.qpos[b.sim._quat_idx][3]  # the last pose: the sim's quaternion (w, x, y, z)
    assert np.array_equal(got[-1, 4:], q)


def _entities(path: Path) -> dict[str, int]:
    out: dict[str, int] = {}
    for ch in rr.chunk.RrdReader(str(path)).stream():
        out[ch.entity_path] = out.get(ch.entity_path, 0) + ch.num_rows
    return out


def test_rrd_loads_with_the_expected_entities(logged) -> None:
    b, _, rrd = logged
    e = _entities(rrd)
    ticks = round(SECONDS * b.config.monitor_hz) + 1
    for i in range(b.n):
        assert e[f"/world/uav{i}"] == ticks
        assert e[f"/world/lidar/uav{i}"] == round(SECONDS / 0.025) + 1
        assert e[f"/plots/uav{i}/altitude"] == ticks
        # the path in one-second stretches that appear as the time cursor passes them
        assert sum(1 for k in e if k.startswith(f"/world/trajectories/uav{i}/")) == round(SECONDS)
    assert "/world/goals" in e and "/world/dynamic0" in e
    assert b.scene.obstacles and b.scene.dynamic_obstacles  # the scene has both kinds to draw
    for k in range(len(b.scene.obstacles)):
        assert e[f"/world/obstacles/{k}"] == 1  # one static mesh each
    for k in range(len(b.scene.dynamic_obstacles)):
        assert e[f"/world/dynamic{k}/body"] == 1


def test_replay_shows_the_same_flight(logged, tmp_path: Path) -> None:
    _, mcap, rrd = logged
    replay(mcap, tmp_path / "r.rrd")
    a, b = _entities(rrd), _entities(tmp_path / "r.rrd")
    assert set(a) == set(b)
    assert a["/world/uav0"] == b["/world/uav0"] and a["/world/lidar/uav2"] == b["/world/lidar/uav2"]


def test_replay_refuses_other_files(tmp_path: Path) -> None:
    junk = tmp_path / "x.mcap"
    junk.write_text("not mcap")
    with pytest.raises(UserInputError, match="not an MCAP file"):
        replay(junk, tmp_path / "x.rrd")
    from mcap.writer import Writer

    other = tmp_path / "other.mcap"
    with open(other, "wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema("x", "jsonschema", b"{}")
        cid = w.register_channel("/other", "json", sid)
        w.add_message(cid, 0, b"{}", 0)
        w.finish()
    with pytest.raises(UserInputError, match="not a cacda_bench recording"):
        replay(other, tmp_path / "o.rrd")


def test_replay_never_overwrites_its_input_and_keeps_an_earlier_recording_when_it_fails(
        logged, tmp_path: Path) -> None:
    _, mcap, _ = logged
    copy = tmp_path / "t.mcap"
    shutil.copy(mcap, copy)
    kept = copy.read_bytes()
    for out, message in ((copy, "is the MCAP being replayed"), (tmp_path, "is a folder"),
                         (tmp_path / "none" / "r.rrd", "cannot write")):
        with pytest.raises(UserInputError, match=message):
            replay(copy, out)
    assert copy.read_bytes() == kept
    earlier = tmp_path / "earlier.rrd"
    earlier.write_bytes(b"an earlier recording")
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(kept[:2000])  # a recording cut short: unreadable past its header
    with pytest.raises(UserInputError, match="unreadable MCAP"):
        replay(cut, earlier)
    assert earlier.read_bytes() == b"an earlier recording"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cut.mcap", "earlier.rrd", "t.mcap"]  # no part file
    replay(copy, earlier)  # a complete replay takes the name
    assert earlier.read_bytes()[:4] != b"an e" and earlier.stat().st_size > 1000


def test_a_full_disk_stops_logging_and_keeps_the_trial(tmp_path: Path, caplog) -> None:
    b = Bench("scene1", BenchConfig(full_scan_rate=True))
    sink = McapSink(tmp_path / "f.mcap")
    b.listeners.append(sink)
    b.reset(0)

    class FullDisk:
        def log(self, *a: object, **k: object) -> None:
            raise OSError(28, "No space left on device")

    sink.tf = SimpleNamespace(base=FullDisk())  # the channel's writer
    steps = round(2 * sink.flush_s / 0.1)  # past the first block write
    for _ in range(steps):
        b.step(np.zeros((6, 2)))
    assert sink.failed is not None and "No space left" in sink.failed
    assert b.time == pytest.approx(steps * 0.1)  # the trial went on


def test_an_interrupted_trial_leaves_a_readable_mcap(tmp_path: Path) -> None:
    out = tmp_path / "run"
    p = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "cacda_bench.eval",
            "scene3",
            "--trials",
            "1",
            "--methods",
            "nh-orca",
            "--log",
            "mcap",
            "--out",
            str(out),
            "--workers",
            "1",
            "--quiet",
        ]
    )
    mcap = out / "logs" / "nh-orca_000.mcap"
    for _ in range(1200):
        if mcap.exists() and mcap.stat().st_size > 500_000:
            break
        time.sleep(0.05)
    assert p.poll() is None, "the trial ended before it could be interrupted"
    p.send_signal(signal.SIGKILL)
    p.wait()
    n = 0
    with open(mcap, "rb") as f:
        try:
            for _record in StreamReader(f).records:
                n += 1
        except Exception:  # the torn tail of the file
            pass
    assert n > 100


def _fly(scene: str, listeners: list, steps: int, action: tuple[float, float]) -> Bench:
    """A default bench of `scene` with `listeners`, flown `steps` policy steps at `action`."""
    b = Bench(scene, BenchConfig())
    b.listeners += listeners
    b.reset(0)
    for _ in range(steps):
        b.step(np.tile(action, (b.n, 1)))
    return b


def test_scans_in_the_mcap_equal_the_readings(tmp_path: Path) -> None:
    """Every LaserScan decodes with Foxglove's schema to the scan the bench handed out."""
    sink = McapSink(tmp_path / "s.mcap")
    seen: list[np.ndarray] = []

    class Keep(BenchListener):
        def on_policy_scan(self, bench: Bench, t: float, readings: np.ndarray) -> None:
            seen.append(readings[1].astype(float))

    b = _fly("scene2", [sink, Keep()], 15, (0.7, 0.3))
    sink.finish(b, {})
    got = []
    with open(tmp_path / "s.mcap", "rb") as f:
        for _s, _c, msg, dec in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                topics=[topics.scan(1)]):
            assert dec.frame_id == "uav1" and dec.pose.position.z == pytest.approx(b.lidar._origin_body[2])
            assert dec.start_angle == pytest.approx(-math.radians(135))
            assert dec.end_angle == pytest.approx(math.radians(135 - 2 * 270 / 1024))  # the last kept beam
            assert dec.timestamp.seconds + dec.timestamp.nanos / 1e9 == pytest.approx(msg.log_time / 1e9)
            got.append(np.array(dec.ranges))
    assert len(got) == len(seen) == 16
    # every return as read; a beam that hit nothing (the range limit) is logged as +inf (REP 117)
    limit = b.config.lidar.max_range
    assert all(np.array_equal(a, np.where(c >= limit, np.inf, c)) for a, c in zip(got, seen, strict=True))
    assert any(np.isinf(a).any() for a in got) and any(np.isfinite(a).any() for a in got)


def test_px4_topics_carry_the_cascade_state(tmp_path: Path) -> None:
    """The last logged motor commands and local position equal the autopilot's state then."""
    from cacda_bench.px4 import layout

    sink = McapSink(tmp_path / "p.mcap")
    b = _fly("scene1", [sink], 10, (0.6, 0.2))
    x = b.sim.X[2].copy()
    sink.finish(b, {})
    last: dict[str, object] = {}
    with open(tmp_path / "p.mcap", "rb") as f:
        r = make_reader(f, decoder_factories=[Ros1DecoderFactory()])
        for _s, ch, msg, dec in r.iter_decoded_messages(topics=[topics.px4(2, "actuator_motors"),
                                                                 topics.px4(2, "local_position")]):
            assert msg.log_time <= round(b.time * 1e9)
            last[ch.topic] = dec
    motors = last[topics.px4(2, "actuator_motors")]
    np.testing.assert_allclose([motors.m0, motors.m1, motors.m2, motors.m3],  # type: ignore[attr-defined]
                               x[layout.X_U:layout.X_U + 4], rtol=1e-6)
    lp = last[topics.px4(2, "local_position")]
    np.testing.assert_allclose([lp.x, lp.y, lp.z], x[layout.X_NED_POS:layout.X_NED_POS + 3],  # type: ignore[attr-defined]
                               rtol=1e-6, atol=1e-5)


def test_rerun_lidar_hits_lie_at_the_readings_along_the_beams(tmp_path: Path) -> None:
    """Each logged hit is the UAV's position plus the reading along its beam, rotated by the yaw."""
    from cacda_bench.sensors.lidar import DECIMATION, beam_angles

    rs = RerunSink(tmp_path / "h.rrd", chunk_s=math.inf)  # everything kept until finish
    b = _fly("scene2", [rs], 12, (0.8, 0.4))
    ang = beam_angles()[DECIMATION]
    hits = rs._scan_hits(b.config.lidar.max_range)
    for i in range(b.n):
        pts, lengths = hits[i]
        assert sum(lengths) == len(pts) and len(lengths) == len(rs._scan_t) == 13
        start = 0
        for k, n_hit in enumerate(lengths):
            read, pose = rs._scan_read[k][i], rs.scan_poses()[k, i]
            hit = read < b.config.lidar.max_range
            assert n_hit == hit.sum()
            p = pts[start:start + n_hit]
            start += n_hit
            a = ang[hit] + pose[3]
            want = np.c_[pose[0] + read[hit] * np.cos(a), pose[1] + read[hit] * np.sin(a),
                         np.full(n_hit, pose[2])]
            np.testing.assert_allclose(p, want, atol=1e-9)
    assert sum(sum(lengths) for _, lengths in hits) > 0  # scene 2's UAVs see things
    rs.finish(b, {})


def test_header_stamps_equal_the_log_time_over_a_long_trial(tmp_path: Path) -> None:
    """Every stamped topic over 22 s (whole seconds from 5 s on once ran a second early)."""
    mc = McapSink(tmp_path / "long.mcap")
    b = _fly("scene1", [mc], 220, (0.5, 0.1))
    mc.finish(b, {"anc": 0})
    last: dict[str, int] = {}
    n = 0
    with open(tmp_path / "long.mcap", "rb") as f:
        for _s, ch, msg, dec in make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages(
                topics=[topics.TF, *(topics.scan(i) for i in range(b.n))]):
            stamps = [x.timestamp for x in dec.transforms] if ch.topic == topics.TF else [dec.timestamp]
            for st in stamps:
                assert st.seconds * 1_000_000_000 + st.nanos == msg.log_time, (ch.topic, msg.log_time)
            assert msg.log_time >= last.get(ch.topic, -1)
            last[ch.topic] = msg.log_time
            n += 1
    assert max(last.values()) >= 21_900_000_000 and n > 200


def test_every_view_shows_data_on_one_timeline_and_the_trial_streams_as_it_flies(tmp_path: Path) -> None:
    from cacda_bench.record.rerun_sink import plot_views

    rs = RerunSink(tmp_path / "v.rrd")
    b = _fly("scene2", [rs], 25, (0.8, 0.3))  # 2.5 s
    assert len(rs._t) <= b.config.monitor_hz * rs.chunk_s + 1  # what is older went out in chunks
    # two collisions, as the bench reports them: both markers stay
    rs.on_events(b, [SimpleNamespace(uav=0, kind="uav_uav", time=1.0)])
    rs.on_events(b, [SimpleNamespace(uav=3, kind="uav_obstacle", time=2.0)])
    assert len(rs._collisions) == 2
    rs.finish(b, {})
    e = _entities(tmp_path / "v.rrd")
    for name, origin, contents in plot_views(b.n):
        for path in contents or [origin]:
            assert path in e and e[path] > 0, (name, path)
    timelines = set()
    for ch in rr.chunk.RrdReader(str(tmp_path / "v.rrd")).stream():
        timelines |= set(ch.timeline_names) if hasattr(ch, "timeline_names") else set()
    assert "log_time" not in timelines


def test_a_trial_log_records_what_flew(tmp_path: Path) -> None:
    import hashlib

    from cacda_bench.eval.runner import TrialSpec, run_trial
    from cacda_bench.model.scene import load_scene

    scene = load_scene("scene1")
    run_trial(TrialSpec(scene, "nh-orca", 7, 3, str(tmp_path), ("mcap",)))
    with open(tmp_path / "nh-orca_003.mcap", "rb") as f:
        meta = {m.name: dict(m.metadata) for m in make_reader(f).iter_metadata()}
    assert meta["trial"]["method"] == "nh-orca" and meta["trial"]["seed"] == "7"
    assert meta["trial"]["scene"] == "scene1_v1"
    assert meta["trial"]["scene_sha256"] == hashlib.sha256(scene.path.read_bytes()).hexdigest()


def _eval_rerun(out: Path, *extra: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "cacda_bench.eval", "scene2", "--trials", "2", "--methods", "nh-orca",
           "--workers", "2", "--log", "rerun", "--quiet", "--out", str(out), *extra]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


def _free_tcp_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_serve_starts_one_viewer_on_loopback_for_every_worker(tmp_path: Path) -> None:
    """Two workers stream to one served viewer (before: each bound 0.0.0.0:9090, the second crashed eval)."""
    import os
    import re
    import socket

    grpc, web = _free_tcp_port(), _free_tcp_port()
    p = _eval_rerun(tmp_path / "o", "--rerun", "serve", "--rerun-port", str(grpc),
                    "--rerun-web-port", str(web))
    m = re.search(r"pid (\d+)", p.stderr)
    try:
        assert p.returncode == 0, p.stderr
        assert f"http://127.0.0.1:{web}/" in p.stderr and m is not None
        assert json.loads((tmp_path / "o" / "results.json").read_text())["methods"]["nh-orca"]["trials"]
        assert not list((tmp_path / "o" / "logs").glob("*.rrd"))  # streamed, not saved
        with socket.socket() as s:  # bound to loopback only: another local address is refused
            other = socket.gethostbyname(socket.gethostname())
            if other != "127.0.0.1" and not other.startswith("127."):
                assert s.connect_ex((other, grpc)) != 0
    finally:
        if m is not None:
            os.kill(int(m.group(1)), signal.SIGTERM)


def test_a_viewer_that_cannot_start_leaves_rrd_files(tmp_path: Path) -> None:
    import socket

    web = socket.socket()
    web.bind(("127.0.0.1", 0))  # the web port taken: serve cannot start
    p = _eval_rerun(tmp_path / "a", "--rerun", "serve", "--rerun-port", str(_free_tcp_port()),
                    "--rerun-web-port", str(web.getsockname()[1]))
    web.close()
    assert p.returncode == 0, p.stderr
    assert "is in use" in p.stderr and "saving .rrd files" in p.stderr
    assert len(list((tmp_path / "a" / "logs").glob("*.rrd"))) == 2
    fake = socket.socket()  # something listens on the gRPC port but never answers: not a viewer
    fake.bind(("127.0.0.1", 0))
    fake.listen()
    p = _eval_rerun(tmp_path / "b", "--rerun", "serve", "--rerun-port", str(fake.getsockname()[1]))
    fake.close()
    assert p.returncode == 0, p.stderr
    assert "not a Rerun viewer" in p.stderr
    assert len(list((tmp_path / "b" / "logs").glob("*.rrd"))) == 2
    p = _eval_rerun(tmp_path / "c", "--rerun", "connect", "--rerun-port", str(_free_tcp_port()))
    assert p.returncode == 0 and "no viewer listens" in p.stderr
    assert len(list((tmp_path / "c" / "logs").glob("*.rrd"))) == 2


def test_a_viewer_lost_mid_trial_leaves_the_rest_in_the_rrd_file(tmp_path: Path) -> None:
    from cacda_bench.record.viewer import answers, proxy_url, rerun_command

    port = _free_tcp_port()
    server = subprocess.Popen([*rerun_command(), "--serve-web", "--bind", "127.0.0.1", "--port",
                               str(port), "--web-viewer-port", str(_free_tcp_port())],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        end = time.monotonic() + 30
        while not answers("127.0.0.1", port) and time.monotonic() < end:
            time.sleep(0.1)
        sink = RerunSink(tmp_path / "t.rrd", "connect", url=proxy_url("127.0.0.1", port))
        b = _fly("scene2", [sink], 15, (0.5, 0.0))  # 1.5 s streamed
        assert sink.lost is None and not (tmp_path / "t.rrd").exists()
    finally:
        server.kill()
        server.wait()
    for _ in range(30):  # the next chunks find the viewer gone
        b.step(np.tile([0.5, 0.0], (b.n, 1)))
    sink.finish(b, {})
    assert sink.lost is not None
    assert {"/world/uav0", "/world/goals"} <= set(_entities(tmp_path / "t.rrd"))  # the rest, with its scene
