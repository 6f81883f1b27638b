#!/usr/bin/env bash
# The retraining runs (README.md): starts each method, or resumes it exactly from its checkpoint, in the
# background at low priority, one torch thread each, in runs/retrain/METHOD (ignored: checkpoints and
# snapshots never enter git). When a run reaches its budget, the same background job applies the
# declared selection rule (SELECT below) and writes runs/retrain/METHOD/selected.pt and selection.json; a
# run whose selection was interrupted is selected again from the start. Re-running it is safe: a run or
# selection already going is left alone, and so is a run that has reached its budget and been selected
# (a selection.json in a run short of its budget does not stop its training).
#   bash experiments/retrain/run.sh [METHOD ...]     (default: all three)
set -euo pipefail
cd "$(dirname "$0")/../.."
BUDGET=10000000
METHODS=${*:-cacda-crl cacda-drl ppo-nc}
COMMON="--actor-moments warmup --motion world_lag --visibility ring --rotate-layout --shift-layout 5 --random-obstacles \
--goal-obstacles 3 --moving-obstacles 1 --goal-starts 0.25 --likelihood censored --kl-check minibatch \
--fields parked --snapshots --threads 1 --precision fp32 --quiet"
SELECT="--top 4 --crossing-scales 0.5 0.75 1 --repeats 4 --finalists 4 --threads 1"
export OMP_WAIT_POLICY=PASSIVE  # idle OpenMP threads sleep when runs share the cores
# whether run folder $1's last iteration has reached the budget
finished="import json, sys; r = open(sys.argv[1] + '/metrics.jsonl').read().splitlines(); \
sys.exit(0 if r and json.loads(r[-1])['samples_total'] >= $BUDGET else 1)"
for m in $METHODS; do
  out=runs/retrain/$m
  if pgrep -f -- "cacda_bench.train $m .*--out $out( |$)" > /dev/null \
      || pgrep -f -- "cacda_bench.train.select $out( |$)" > /dev/null; then
    echo "$m: running"; continue
  fi
  if [ -f "$out/selection.json" ] && python -c "$finished" "$out" 2> /dev/null; then
    echo "$m: trained and selected ($out/selected.pt)"; continue
  fi
  extra=""
  if [ "$m" = cacda-crl ]; then
    extra="--stage1-scale 0.33 1 --stage2-rehearsal 1 --rehearsal-scale 0.33 1 --rehearsal-uavs 4 12"
  fi
  resume=""
  [ -f "$out/checkpoint.pt" ] && resume="--resume"
  mkdir -p "$out"
  # the selection only once the last iteration has reached the budget (a SIGTERM stop also exits 0)
  # shellcheck disable=SC2086
  nohup nice -n 10 bash -c "
    python -m cacda_bench.train $m --budget $BUDGET --out $out $resume $COMMON $extra || exit
    python -c \"\$0\" $out || exit 0
    python -m cacda_bench.train.select $out $SELECT" "$finished" >> "$out/train.log" 2>&1 &
  echo "$m: started ${resume:-new} (pid $!)"
done
