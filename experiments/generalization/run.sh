#!/usr/bin/env bash
# The leaderboard's flights: every family at rising density, each method over SEEDS seeds (one trial per
# generated scene), results in experiments/generalization/runs/FAMILY-DENSITY/ (eval's usual outputs).
#   bash experiments/generalization/run.sh [SEEDS] [METHODS]      (default 0-49, Table 5's four)
# Then: python experiments/generalization/leaderboard.py  -> leaderboard.md, density.png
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
for key in $(printf '%s\n' "${!GRID[@]}" | sort); do
  python -m cacda_bench.eval "${GRID[$key]}" --seeds "$SEEDS" --methods "$METHODS" --quiet --force \
    --out "experiments/generalization/runs/$key"
done
