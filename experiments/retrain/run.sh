#!/usr/bin/env bash
# The retraining runs (README.md): starts each method, or resumes it exactly from its checkpoint, in the
# background at low priority, one torch thread each, in runs/retrain/METHOD (ignored: checkpoints and
# snapshots never enter git). Re-running it is safe: a run already going is left alone.
#   bash experiments/retrain/run.sh [METHOD ...]     (default: all three)
set -euo pipefail
cd "$(dirname "$0")/../.."
BUDGET=10000000
METHODS=${*:-cacda-crl cacda-drl ppo-nc}
COMMON="--actor-moments warmup --motion world_lag --visibility ring --rotate-layout --shift-layout 5 --random-obstacles \
--goal-obstacles 3 --moving-obstacles 1 --goal-starts 0.25 --likelihood censored --kl-check minibatch \
--fields parked --snapshots --threads 1 --precision fp32 --quiet"
export OMP_WAIT_POLICY=PASSIVE  # idle OpenMP threads sleep when runs share the cores
for m in $METHODS; do
  out=runs/retrain/$m
  if pgrep -f -- "cacda_bench.train $m .*--out $out( |$)" > /dev/null; then
    echo "$m: running"; continue
  fi
  extra=""
  if [ "$m" = cacda-crl ]; then
    extra="--stage1-scale 0.33 1 --stage2-rehearsal 1 --rehearsal-scale 0.33 1 --rehearsal-uavs 4 12"
  fi
  resume=""
  [ -f "$out/checkpoint.pt" ] && resume="--resume"
  mkdir -p "$out"
  # shellcheck disable=SC2086
  nohup nice -n 10 python -m cacda_bench.train "$m" --budget $BUDGET --out "$out" $resume $COMMON $extra \
    >> "$out/train.log" 2>&1 &
  echo "$m: started ${resume:-new} (pid $!)"
done
