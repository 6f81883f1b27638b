#!/usr/bin/env bash
# The leaderboard's flights: every family at rising density, each method over SEEDS seeds (one trial per
# generated scene), results in experiments/generalization/runs/FAMILY-DENSITY/ (eval's usual outputs).
#   bash experiments/generalization/run.sh [SEEDS] [METHODS]      (default 0-49, Table 5's four)
# Then: python experiments/generalization/leaderboard.py  -> leaderboard.md, density.png
# Re-running it resumes: a grid point whose results.json is complete for these seeds and methods is kept
# (delete its folder, or FORCE=1, to fly it again, e.g. after the shipped actors change).
set -euo pipefail
cd "$(dirname "$0")/../.."
SEEDS=${1:-0-49}
METHODS=${2:-nh-orca,cacda-crl,cacda-drl,ppo-nc}
declare -A GRID=(
  [swap-n4]="family:swap:n=4" [swap-n8]="family:swap:n=8,radius=7" [swap-n12]="family:swap:n=12,radius=8"
  [swap-n24]="family:swap:n=24,radius=12"
  [pillars-p2]="family:pillars:pillars=2" [pillars-p4]="family:pillars:pillars=4"
  [pillars-p8]="family:pillars:pillars=8"
  [crossing-m0]="family:crossing:movers=0" [crossing-m1]="family:crossing:movers=1"
  [crossing-m2]="family:crossing:movers=2"
  [polygons-c3]="family:polygons:count=3" [polygons-c6]="family:polygons:count=6"
  [polygons-c10]="family:polygons:count=10"
)
done_for() {  # complete results for seeds $1 and methods $2 in folder $3
  python - "$@" <<'PY'
import json, sys
from pathlib import Path
seeds, methods, out = sys.argv[1], sys.argv[2].split(","), Path(sys.argv[3]) / "results.json"
lo, _, hi = seeds.partition("-")
n = int(hi or lo) - int(lo) + 1
try:
    r = json.loads(out.read_text())
    ok = (not r["partial"] and r["seed"] == int(lo) and sorted(r["methods"]) == sorted(methods)
          and all(len(m["trials"]) == n for m in r["methods"].values()))
except (OSError, ValueError, KeyError, TypeError):
    ok = False
sys.exit(0 if ok else 1)
PY
}
for key in $(printf '%s\n' "${!GRID[@]}" | sort); do
  if [ "${FORCE:-0}" != 1 ] && done_for "$SEEDS" "$METHODS" "experiments/generalization/runs/$key"; then
    echo "$key: kept"; continue
  fi
  python -m cacda_bench.eval "${GRID[$key]}" --seeds "$SEEDS" --methods "$METHODS" --quiet --force \
    --out "experiments/generalization/runs/$key"
done
