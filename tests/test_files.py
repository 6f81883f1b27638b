"""Policy/checkpoint files: lossless in both written formats (exact resume depends on it)."""

from __future__ import annotations

import io
import zlib
from pathlib import Path

import numpy as np
import pytest
import torch

from cacda_bench.policies.files import MAGIC, MAGIC_ZLIB, read_checkpoint, write_compressed
from cacda_bench.policies.network import ActorCritic


def _obj() -> dict[str, object]:
    torch.manual_seed(0)
    net = ActorCritic(lidar=True)
    opt = torch.optim.Adam(net.parameters())
    net.value(torch.rand(4, 3, 512), torch.randn(4, 6)).sum().backward()
    opt.step()
    return {"model": net.state_dict(), "opt": opt.state_dict(), "rng": torch.get_rng_state(), "odd": b"x" * 7}


def _equal(a: object, b: object) -> bool:
    if isinstance(a, dict):
        return isinstance(b, dict) and a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, torch.Tensor):
        return isinstance(b, torch.Tensor) and a.dtype == b.dtype and torch.equal(a, b)
    return a == b


def test_written_files_read_back_bit_exact_and_the_older_format_still_reads(tmp_path: Path) -> None:
    obj = _obj()
    write_compressed(obj, tmp_path / "new.pt")
    assert (tmp_path / "new.pt").read_bytes().startswith(MAGIC)
    assert _equal(read_checkpoint(tmp_path / "new.pt"), obj)
    buf = io.BytesIO()
    torch.save(obj, buf)
    (tmp_path / "old.pt").write_bytes(MAGIC_ZLIB + zlib.compress(buf.getvalue(), 1))
    (tmp_path / "plain.pt").write_bytes(buf.getvalue())
    assert _equal(read_checkpoint(tmp_path / "old.pt"), obj)
    assert _equal(read_checkpoint(tmp_path / "plain.pt"), obj)
    assert not list(tmp_path.glob("*.tmp"))  # the atomic write leaves no partial file


class _Crafted:
    def __init__(self, marker: Path):
        self.marker = marker

    def __reduce__(self) -> tuple:
        return (Path.touch, (self.marker,))


def test_a_crafted_file_is_refused_without_running_its_code(tmp_path: Path) -> None:
    from cacda_bench.errors import UserInputError

    marker = tmp_path / "ran"
    buf = io.BytesIO()
    torch.save({"method": "cacda-crl", "actor": _Crafted(marker)}, buf)
    for f, data in ((tmp_path / "plain.pt", buf.getvalue()), (tmp_path / "packed.pt", None)):
        if data is None:
            write_compressed({"method": "cacda-crl", "actor": _Crafted(marker)}, f)
        else:
            f.write_bytes(data)
        with pytest.raises(UserInputError, match=f"{f}: refused: loading it would run code"):
            read_checkpoint(f)
    assert not marker.exists()
    # what the trainer writes (numpy state, generator states, bytes) still loads
    state = {"pos": np.zeros((2, 3)), "rng": np.random.default_rng(0).bit_generator.state, "b": b"x"}
    write_compressed(state, tmp_path / "ok.pt")
    back = read_checkpoint(tmp_path / "ok.pt")
    assert np.array_equal(back["pos"], state["pos"]) and back["rng"] == state["rng"] and back["b"] == b"x"
