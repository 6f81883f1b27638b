"""`python -m cacda_bench.replay FILE.mcap [--out FILE.rrd]`: a recorded trial as a Rerun recording."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cacda_bench.errors import UserInputError


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m cacda_bench.replay", description=__doc__)
    ap.add_argument("mcap", type=Path)
    ap.add_argument("--out", type=Path, default=None, help="default: beside the MCAP, .rrd")
    args = ap.parse_args(argv)
    from cacda_bench.record.replay import replay

    out = args.out or args.mcap.with_suffix(".rrd")
    try:
        counts = replay(args.mcap, out)
    except UserInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"{out}: {sum(counts.values())} messages from {len(counts)} topics")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
