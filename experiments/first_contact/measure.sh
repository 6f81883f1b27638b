#!/usr/bin/env bash
# The newcomer's wait: the README's main job, `python -m cacda_bench.eval scene2 --trials 20`, cold (numba's
# cache empty, as on a fresh install's first run) and warm (the run after it), REPEATS times; medians.
#   bash experiments/first_contact/measure.sh [REPEATS]     -> experiments/first_contact/results.md
# Measure on an idle machine (the figures in the README are from one; other work on the cores shows as time).
set -euo pipefail
cd "$(dirname "$0")/../.."
REPEATS=${1:-2}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cold=() warm=()
for r in $(seq "$REPEATS"); do
  export NUMBA_CACHE_DIR="$tmp/numba$r"
  for kind in cold warm; do
    s=$(date +%s.%N)
    python -m cacda_bench.eval scene2 --trials 20 --quiet --force --out "$tmp/out" > /dev/null
    t=$(python -c "print(f'{$(date +%s.%N) - $s:.1f}')")
    if [ "$kind" = cold ]; then cold+=("$t"); else warm+=("$t"); fi
    echo "repeat $r $kind: $t s"
  done
done
python - "${cold[*]}" "${warm[*]}" "$REPEATS" <<'PY' > experiments/first_contact/results.md
import platform, statistics, sys
cold, warm = ([float(x) for x in a.split()] for a in sys.argv[1:3])
print("# First contact: the README's main job on this machine\n")
print(f"`bash experiments/first_contact/measure.sh {sys.argv[3]}`: `python -m cacda_bench.eval scene2 --trials 20` "
      "(80 trials: the four methods, 20 each, 2 workers), cold with numba's cache empty (a fresh install's first "
      "run), then warm.\n")
print("| run | median wall (s) | each (s) |\n|---|---|---|")
print(f"| cold | {statistics.median(cold):.1f} | {', '.join(f'{x:.1f}' for x in cold)} |")
print(f"| warm | {statistics.median(warm):.1f} | {', '.join(f'{x:.1f}' for x in warm)} |\n")
print(f"Python {platform.python_version()}, {platform.machine()}, {platform.processor() or 'cpu'}")
PY
cat experiments/first_contact/results.md
