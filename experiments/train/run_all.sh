#!/usr/bin/env bash
# Train the three methods under equal budgets (agent-steps), in the background, at low priority,
# one torch thread each. Re-running resumes every run exactly from its checkpoint.
#   bash experiments/train/run_all.sh [BUDGET] [METHOD ...]     (default: all three methods)
#   MOTION=world_lag bash experiments/train/run_all.sh BUDGET    (the 2-D motion model, train/sim2d.py;
#     resuming a unicycle run with world_lag trains the rest of BUDGET as a new stage)
#   VISIBILITY=ring ...  (how the LiDAR sees other UAVs, train/sim2d.py; a change also starts a new stage)
# On 2 cores, two runs at a time train faster in total than three (less contention).
set -euo pipefail
cd "$(dirname "$0")/../.."
BUDGET=${1:-3000000}
shift || true
METHODS=${*:-cacda-crl cacda-drl ppo-nc}
MOTION=${MOTION:-unicycle}
VISIBILITY=${VISIBILITY:-full}
# idle OpenMP threads must sleep, not spin, when three runs share two cores
export OMP_WAIT_POLICY=PASSIVE
for m in $METHODS; do
  out=experiments/train/$m
  mkdir -p "$out"
  resume=""
  [ -f "$out/checkpoint.pt" ] && resume="--resume"
  nohup nice -n 10 python -m cacda_bench.train "$m" --budget "$BUDGET" --motion "$MOTION" --visibility "$VISIBILITY" --out "$out" --threads 1 \
    --checkpoint-minutes 5 --snapshots --quiet $resume > "$out/train.log" 2>&1 &
  echo "$m: pid $! -> $out (log: $out/train.log)"
done
