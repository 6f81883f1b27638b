#!/usr/bin/env bash
# Table 5 on the bench: scenes 1-3 x 20 trials x the four methods, then the side-by-side table.
#   bash experiments/table5/run.sh [TRIALS]          (about 5-10 min on 2 cores)
# Each scene's folder holds eval's results.json / results.md / config.json (with every policy's
# file, sha256 and training state) and one trajectory figure per method.
set -euo pipefail
cd "$(dirname "$0")/../.."
TRIALS=${1:-20}
for s in scene1 scene2 scene3; do
  python -m cacda_bench.eval "$s" --trials "$TRIALS" --quiet --force --out "experiments/table5/$s"
done
python experiments/table5/compare.py
