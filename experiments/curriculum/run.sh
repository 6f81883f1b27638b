#!/usr/bin/env bash
# CRL's stage 2 with and without stage-1 rehearsal and a turned layout, on the bench: each run's
# current in-loop selected actor (policy.pt) in scenes 1-3 x TRIALS trials (eval's seeds), then the
# comparison table of every run that has results.
#   bash experiments/curriculum/run.sh [TRIALS] [RUN ...]   (about 6 min per run on 2 cores at 20 trials)
# Runs (experiments/train/RUN; default all six): cacda-crl-scale (stage 1 scaled, stage 2 as the paper),
# cacda-crl-rehearse (the same stage 1; stage 2 with --stage2-rehearsal 2), and (2026-12-16) each of
# them resumed with --rotate-layout: cacda-crl-scale-rotate, cacda-crl-rehearse-rotate, and (2026-12-17)
# those resumed with --shift-layout 5 as well: cacda-crl-scale-shift, cacda-crl-rehearse-shift, and
# (2026-12-17) the first of them resumed with --random-obstacles: cacda-crl-scale-randobst, and (also
# 2026-12-17) that one resumed with --moving-obstacles 2 --stage2-rehearsal 3: cacda-crl-rehearse-moving, and
# (2026-12-17) with --stage2-rehearsal 3 --rehearsal-scale 0.33 1 --rehearsal-uavs 4 12: cacda-crl-rehearse-sparse.
set -euo pipefail
cd "$(dirname "$0")/../.."
TRIALS=${1:-20}
shift || true
RUNS=${*:-cacda-crl-scale cacda-crl-rehearse cacda-crl-scale-rotate cacda-crl-rehearse-rotate
  cacda-crl-scale-shift cacda-crl-rehearse-shift cacda-crl-scale-randobst cacda-crl-rehearse-moving
  cacda-crl-rehearse-sparse}
for run in $RUNS; do
  for s in scene1 scene2 scene3; do
    python -m cacda_bench.eval "$s" --trials "$TRIALS" --quiet --methods cacda-crl \
      --policy "cacda-crl=experiments/train/$run/policy.pt" --force --out "experiments/curriculum/$run/$s"
  done
done
python experiments/curriculum/compare.py
