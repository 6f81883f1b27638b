"""Policy and checkpoint files: torch bytes, zlib-compressed (lossless, so resume stays exact;
about 0.75x the size of the plain file for these networks and their optimizer states)."""

from __future__ import annotations

import io
import os
import zlib
from pathlib import Path
from typing import Any

import torch

MAGIC = b"CACDA-ZLIB1\n"  # zlib-compressed torch.save bytes follow (lossless: exact resume)
SELECTED = "selected.pt"  # train/select.py's choice among a run's snapshots; eval flies it first


def write_compressed(obj: dict[str, Any], path: Path) -> None:
    """Atomically write `obj` as zlib-compressed torch bytes (about 0.75x the size here)."""
    buf = io.BytesIO()
    torch.save(obj, buf)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(MAGIC + zlib.compress(buf.getvalue(), 1))
    os.replace(tmp, path)


def read_checkpoint(path: Path) -> Any:
    """A file written by `write_compressed` or a plain `torch.save` file."""
    data = Path(path).read_bytes()
    if data.startswith(MAGIC):
        data = zlib.decompress(data[len(MAGIC):])
    return torch.load(io.BytesIO(data), weights_only=False, map_location="cpu")
