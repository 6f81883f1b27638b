"""Policy and checkpoint files: torch bytes, byte-shuffled and zlib-compressed (lossless, so
resume stays exact). The shuffle stores byte k of every 4-byte word together, so the float32
tensors' exponent bytes sit side by side and compress: 0.67x the plain file against 0.74x for
zlib alone, measured on cacda-drl's stage-2 checkpoint at 2.01 M samples (networks and their Adam
moments, 27.4 MB plain)."""

from __future__ import annotations

import io
import os
import pickle
import zlib
from pathlib import Path
from typing import Any

import numpy as np
import torch

from cacda_bench.errors import UserInputError

MAGIC_ZLIB = b"CACDA-ZLIB1\n"  # zlib-compressed torch.save bytes follow (older files)
MAGIC = b"CACDA-ZLIB2\n"  # the plain length (8 bytes, little-endian), then zlib of the 4 byte planes
SELECTED = "selected.pt"  # train/select.py's choice among a run's snapshots; eval flies it first


def _planes(data: bytes) -> bytes:
    words = np.frombuffer(data + bytes(-len(data) % 4), np.uint8).reshape(-1, 4)
    return words.T.tobytes()


def _unplanes(planes: bytes, n: int) -> bytes:
    return np.frombuffer(planes, np.uint8).reshape(4, -1).T.tobytes()[:n]


def write_compressed(obj: dict[str, Any], path: Path) -> None:
    """Atomically write `obj` as byte-shuffled, zlib-compressed torch bytes."""
    buf = io.BytesIO()
    torch.save(obj, buf)
    data = buf.getvalue()
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(MAGIC + len(data).to_bytes(8, "little") + zlib.compress(_planes(data), 1))
    os.replace(tmp, path)


def _safe_globals() -> list[Any]:
    """What a checkpoint may hold besides tensors and plain containers: numpy arrays (the simulator's
    state, generator states) and bytes. Nothing that runs code."""
    try:
        from numpy._core.multiarray import _reconstruct
    except ImportError:  # numpy < 2
        from numpy.core.multiarray import _reconstruct  # type: ignore[no-redef]
    dtypes = [type(np.dtype(c)) for c in ("f4", "f8", "i4", "i8", "u1", "u4", "u8", "?")]
    return [_reconstruct, np.ndarray, np.dtype, bytes, *dtypes]


def read_checkpoint(path: Path) -> Any:
    """A file written by `write_compressed` (either version) or a plain `torch.save` file, loaded
    without running code (torch's weights-only unpickler, numpy arrays allowed): a file that needs
    anything else is refused (UserInputError naming it)."""
    data = Path(path).read_bytes()
    if data.startswith(MAGIC):
        head = len(MAGIC) + 8
        data = _unplanes(zlib.decompress(data[head:]), int.from_bytes(data[len(MAGIC):head], "little"))
    elif data.startswith(MAGIC_ZLIB):
        data = zlib.decompress(data[len(MAGIC_ZLIB):])
    try:
        with torch.serialization.safe_globals(_safe_globals()):
            return torch.load(io.BytesIO(data), weights_only=True, map_location="cpu")
    except pickle.UnpicklingError as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise UserInputError(f"{path}: refused: loading it would run code or build objects other than "
                             f"tensors, numbers and numpy arrays ({first})") from None
