"""The protobuf wire encoding of the MCAP sink's hot messages (frame transforms, scan headers), written by
hand from the Foxglove schemas' field numbers so a tick costs bytes joins, not message objects; and the
JSON schemas of the JSON topics."""

from __future__ import annotations

import json
import struct

import foxglove
import foxglove.mcap
from foxglove.messages import (
    LaserScan,
    Pose,
    Timestamp,
)


def timestamp(t: float) -> Timestamp:
    """The header stamp of time t: the log time's integer nanoseconds split (no float rounding of the
    fraction, which put 4.9999999 s at 4 s + 1e9 ns -> 4 s)."""
    sec, nsec = divmod(_ns(t), 1_000_000_000)
    return Timestamp(sec=sec, nsec=nsec)


def _ns(t: float) -> int:
    return round(t * 1e9)


# --- protobuf wire format for the two hot messages (foxglove.FrameTransforms, foxglove.LaserScan)
def _varint(v: int) -> bytes:
    if v < 0x80:
        return _BYTE[v]
    out = bytearray()
    while True:
        b = v & 0x7F
        v >>= 7
        if v:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


_BYTE = [bytes((i,)) for i in range(256)]


def _ts_field(t: float) -> bytes:
    """Field 1 (timestamp) of FrameTransform and LaserScan: Timestamp {sec = 1, nsec = 2}."""
    ts = timestamp(t)
    body = (b"\x08" + _varint(ts.sec) if ts.sec else b"") + (b"\x10" + _varint(ts.nsec) if ts.nsec else b"")
    return b"\x0a" + _varint(len(body)) + body


def _frame_head(child: str) -> bytes:
    """FrameTransform fields 2 and 3: parent "world", the child frame."""
    c = child.encode()
    return b"\x12\x05world\x1a" + _varint(len(c)) + c


# translation (4): Vector3 {x = 1, y = 2, z = 3}; rotation (5): Quaternion {x, y, z, w = 1..4}
_POSE = struct.Struct("<BBBdBdBdBBBdBdBdBd")


def _frame(ts: bytes, head: bytes, x: float, y: float, z: float, qx: float, qy: float, qz: float,
           qw: float) -> bytes:
    """One `transforms` entry (field 1) of FrameTransforms."""
    ft = ts + head + _POSE.pack(0x22, 27, 0x09, x, 0x11, y, 0x19, z, 0x2A, 36, 0x09, qx, 0x11, qy, 0x19, qz,
                                0x21, qw)
    n = len(ft)
    return (_BYTE[n] if n < 0x80 else _varint(n)).join((b"\x0a", ft))


def _scan_head(frame: str, pose: Pose, half: float, gap: float) -> bytes:
    """A LaserScan's frame, pose and angles as the SDK encodes them (no timestamp, no ranges)."""
    enc = LaserScan(timestamp=Timestamp(sec=0, nsec=0), frame_id=frame, pose=pose, start_angle=-half,
                    end_angle=half - gap, ranges=[], intensities=[]).encode()
    if enc.startswith(b"\x0a\x00"):  # the empty timestamp: ours goes first instead
        enc = enc[2:]
    return enc


def _json_schema(name: str, props: dict[str, str]) -> foxglove.Schema:
    schema = {
        "title": name,
        "type": "object",
        "properties": {k: {"type": v} for k, v in props.items()},
        "required": list(props),
    }
    return foxglove.Schema(name=name, encoding="jsonschema", data=json.dumps(schema).encode())

