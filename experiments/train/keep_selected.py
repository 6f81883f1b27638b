"""Keep a run's chosen actor a candidate of its continuation's selection, where snapshots were lost.

`train.select` always re-flies the snapshot that the run's last `selection.json` chose; snapshots are
not committed (tens of MB per run), so on a fresh clone the continuation would lose that candidate.
The run's committed `selected.pt` is that actor: copy it to the continuation's snapshot of that
iteration where none is there (the run scripts call this when they make a continuation).

    python experiments/train/keep_selected.py experiments/train/SOURCE experiments/train/CONTINUATION
"""

from __future__ import annotations

import json
import shutil
import sys
from pathlib import Path


def main(src: Path, out: Path) -> int:
    sel, chosen = src / "selected.pt", src / "selection.json"
    if not (sel.is_file() and chosen.is_file()):
        return 0
    it = json.loads(chosen.read_text()).get("selected_iteration")
    if it is None:
        return 0
    snap = out / "snapshots" / f"iter{int(it):05d}.pt"
    if not snap.exists():
        snap.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(sel, snap)
        print(f"{snap}: {sel} (iteration {int(it)}, the source's selected actor)")
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print("usage: python experiments/train/keep_selected.py SOURCE_RUN CONTINUATION_RUN", file=sys.stderr)
        raise SystemExit(2)
    raise SystemExit(main(Path(sys.argv[1]), Path(sys.argv[2])))
