#!/usr/bin/env bash
# Train the three methods under equal budgets (agent-steps), in the background, at low priority,
# one torch thread each. Re-running resumes every run exactly from its checkpoint.
#   bash experiments/train/run_all.sh [BUDGET] [METHOD ...]     (default: all three methods)
#   MOTION=world_lag bash experiments/train/run_all.sh BUDGET    (the 2-D motion model, train/sim2d.py;
#     resuming a unicycle run with world_lag trains the rest of BUDGET as a new stage)
#   VISIBILITY=ring ...  (how the LiDAR sees other UAVs, train/sim2d.py; a change also starts a new stage)
#   LAYOUT="--rotate-layout --shift-layout 5" SUFFIX=-shift ...  (stage 2's layout moved at every reset,
#     ours; a change starts a new stage). With SUFFIX the run is experiments/train/METHOD$SUFFIX, which
#     starts as a copy of experiments/train/METHOD (checkpoint, metrics, policies) where it does not
#     exist yet, so the shipped run stays as it is.
#   FROM=-shift LAYOUT="--rotate-layout --shift-layout 5 --random-obstacles" SUFFIX=-randobst ...
#     (the copy is made from experiments/train/METHOD$FROM instead: a continuation of a continuation)
#   FROM=-randobst LAYOUT="--rotate-layout --shift-layout 5 --random-obstacles --moving-obstacles 2" \
#     SUFFIX=-moving ...   (2026-12-17: two random discs also cross the field at every reset)
#   FROM=-randobst LAYOUT="--rotate-layout --shift-layout 5 --random-obstacles" SUFFIX=-long ...
#     (2026-12-17: the same stage, more samples; the copy takes the stage's snapshots too, so that
#     train.select sees all of its candidates)
#   FROM=-long LAYOUT="--rotate-layout --shift-layout 5 --random-obstacles --goal-obstacles 3" SUFFIX=-goal ...
#     (2026-12-17: three random obstacles also stand 2-6 m before random UAVs' goals at every reset)
#   FROM=-goal LAYOUT="--rotate-layout --shift-layout 5 --random-obstacles --goal-obstacles 3 --sigma 0.15" \
#     SUFFIX=-sigma ...   (2026-12-17: the same stage exploring with sigma 0.15 instead of 0.3; LAYOUT
#     carries any further trainer options)
#   FROM=-sigma LAYOUT="... --sigma 0.15 --clearance 2" SUFFIX=-clear ...   (2026-12-18: the reward also
#     shapes the approach to the nearest obstacle within 2 m as eq. 9 does a neighbour's, ours)
#   FROM=-sigma LAYOUT="... --sigma 0.15 --proximity 0.1 1.5" SUFFIX=-prox ...   (2026-12-18: the reward
#     also charges every step within 1.5 m of an obstacle, 0.1 at contact, ours; not refunded)
#   FROM=-sigma LAYOUT="... --sigma 0.15 --t-max 32000 --eval-every 2" SUFFIX=-batch ...   (2026-12-21:
#     four times Table 2's samples per update, in-loop evaluations every 64 000 samples)
#   FROM=-goal LAYOUT="--rotate-layout --shift-layout 5 --random-obstacles --goal-obstacles 3 --gae-lambda 0.5" \
#     SUFFIX=-lam ...   (2026-12-21: the goal stage, sigma 0.3, with GAE lambda 0.5 instead of 0.95)
#   FROM=-lam LAYOUT="... --gae-lambda 0.5 --critic-lr 1e-4 --carry-optimizer" SUFFIX=-lrv ...   (2026-12-21:
#     the lambda stage fitting its critic with Adam's step 1e-4 instead of 1e-3, beta and moments carried)
#   FROM=-lrv LAYOUT="... --gae-lambda 0.5 --critic-lr 3e-4 --carry-optimizer" SUFFIX=-lrv3 ...   (2026-12-21:
#     the same stage with the critic's step 3e-4, between the two)
#   MOTION=world_lag VISIBILITY=ring FROM=-lrv LAYOUT="... --critic-lr 3e-4 --goal-starts 0.25 --carry-optimizer --precision fp32" \
#     SUFFIX=-gstart ... 9050000 cacda-drl ppo-nc   (2026-12-23: -lrv3's stage with a quarter of the UAVs of
#     every reset started 1-5 m from their goals, as cacda-crl-gstart; READMEs in the run folders)
# On 2 cores, two runs at a time train faster in total than three (less contention).
set -euo pipefail
cd "$(dirname "$0")/../.."
BUDGET=${1:-3000000}
shift || true
METHODS=${*:-cacda-crl cacda-drl ppo-nc}
MOTION=${MOTION:-unicycle}
VISIBILITY=${VISIBILITY:-full}
LAYOUT=${LAYOUT:-}
SUFFIX=${SUFFIX:-}
FROM=${FROM:-}
# idle OpenMP threads must sleep, not spin, when three runs share two cores
export OMP_WAIT_POLICY=PASSIVE
for m in $METHODS; do
  out=experiments/train/$m$SUFFIX
  src=experiments/train/$m$FROM
  # (a folder holding only its README, written before the run, is made too)
  if [ -n "$SUFFIX" ] && [ ! -f "$out/checkpoint.pt" ] && [ -f "$src/checkpoint.pt" ]; then
    mkdir -p "$out"
    cp "$src"/{checkpoint.pt,config.json,metrics.jsonl} "$out"/
    cp "$src"/policy*.pt "$out"/ 2>/dev/null || true
    # the source's last selection, so that its choice stays a candidate of the continuation's
    if [ -f "$src/selection.json" ]; then cp "$src/selection.json" "$out"/; fi
    if [ -d "$src/snapshots" ]; then cp -r "$src/snapshots" "$out"/; fi
    # snapshots are not committed: the source's committed selected actor stands in for its chosen snapshot
    python experiments/train/keep_selected.py "$src" "$out"
  fi
  mkdir -p "$out"
  resume=""
  [ -f "$out/checkpoint.pt" ] && resume="--resume"
  # shellcheck disable=SC2086
  nohup nice -n 10 python -m cacda_bench.train "$m" --budget "$BUDGET" --motion "$MOTION" --visibility "$VISIBILITY" --out "$out" --threads 1 \
    --checkpoint-minutes 5 --snapshots --quiet $LAYOUT $resume > "$out/train.log" 2>&1 &
  echo "$m: pid $! -> $out (log: $out/train.log)"
done
