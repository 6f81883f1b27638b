"""The repository's own rules, checked on the checkout: no tracked file over 5 MB (model files, snapshots
and checkpoints stay out of git, `.gitignore`), except the run artefacts listed in
`tests/legacy_artefacts.txt`, which are leaving in batches and whose list may only shrink."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LIMIT = 5_000_000  # bytes
LEGACY = ROOT / "tests" / "legacy_artefacts.txt"


def _tracked() -> dict[str, int]:
    try:
        out = subprocess.run(["git", "-C", str(ROOT), "ls-files", "-z"], capture_output=True,
                             check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        pytest.skip("needs a git checkout")
    names = [n for n in out.decode().split("\0") if n]
    return {n: (ROOT / n).stat().st_size for n in names if (ROOT / n).is_file()}


def _legacy() -> set[str]:
    return {ln.strip() for ln in LEGACY.read_text().splitlines() if ln.strip() and not ln.startswith("#")}


def test_no_tracked_file_is_over_the_size_limit() -> None:
    tracked, legacy = _tracked(), _legacy()
    big = sorted(f"{n} ({s / 1e6:.1f} MB)" for n, s in tracked.items() if s > LIMIT and n not in legacy)
    assert not big, (f"tracked files over {LIMIT / 1e6:g} MB: {', '.join(big)}; keep run artefacts out of "
                     "git (.gitignore) and ship only small records")


def test_the_legacy_list_names_only_files_still_tracked() -> None:
    tracked = _tracked()
    gone = sorted(n for n in _legacy() if n not in tracked)
    assert not gone, f"{LEGACY.name}: no longer tracked, delete their lines: {', '.join(gone)}"
