#!/usr/bin/env bash
# The two CRL runs of 2026-12-16, started or resumed exactly from their checkpoints, in the background
# at low priority, one torch thread each (world_lag motion, ring visibility, as the bench flies):
#   cacda-crl-scale     stage 1 on Table 3's crossing scaled by U(0.33, 1), stage 2 as the paper
#   cacda-crl-rehearse  the same stage 1; stage 2 keeps 2 of its 8 environments in that crossing
# and the two of 2026-12-16, copies of those two at the end of 2026-12-16 (2.08 M / 1.86 M samples)
# resumed with --rotate-layout, whose rest of the budget is a new stage "stage2_rotate" flying the
# obstacle field turned by a random angle at every reset:
#   cacda-crl-scale-rotate, cacda-crl-rehearse-rotate
# and the two of 2026-12-17, copies of those two at the end of 2026-12-16 (2.38 M / 2.08 M samples)
# resumed with --shift-layout 5 as well, whose rest is a new stage "stage2_rotate_shift5" where every
# reset also moves the starts and goals by a random vector within 5 m:
#   cacda-crl-scale-shift, cacda-crl-rehearse-shift
# and the one of 2026-12-17, a copy of cacda-crl-scale-shift at the end of 2026-12-17 (2.75 M samples,
# made here where it does not exist yet) resumed with --random-obstacles as well, whose rest is a new
# stage "stage2_rotate_shift5_randobst" where every reset also redraws the obstacles' shapes:
#   cacda-crl-scale-randobst
# and the one of 2026-12-17, a copy of cacda-crl-scale-randobst at the end of 2026-12-17 (3.51 M samples)
# resumed with --moving-obstacles 2 --stage2-rehearsal 3 --rehearsal-scale 0.4 1 as well, whose rest is a
# new stage "stage2_rotate_shift5_randobst_moving2_rehearse3" where every reset also sends two random
# discs across the field (train/obstacles.py's Movers) and 3 of the 8 environments fly stage 1's crossing
# scaled by U(0.4, 1) (crossings below 0.4 are too dense for every actor:
# experiments/curriculum/crossing_scales.md):
#   cacda-crl-rehearse-moving
# and the one of 2026-12-17, the same copy resumed with --stage2-rehearsal 3 --rehearsal-scale 0.33 1
# --rehearsal-uavs 4 12 (no movers), a new stage "stage2_rotate_shift5_randobst_rehearse3u4-12" where 3 of
# the 8 environments fly stage 1's crossing scaled by U(0.33, 1) with 4 to 12 of its UAVs (scene 1 is 6
# UAVs on a 6 m circle; the 12-UAV crossing at that size is twice as crowded and no actor solves it):
#   cacda-crl-rehearse-sparse
# and its continuation (made here from cacda-crl-rehearse-sparse at 4.41 M samples) with 1 of the 8
# environments rehearsing instead of 3, so that the obstacle field gets 7/8 of the samples again:
#   cacda-crl-rehearse1-sparse
# and the one of 2026-12-17, a copy of that one at 5.07 M samples resumed with --goal-obstacles 3 as well,
# whose rest is a new stage "..._goal3" where every reset also puts three random obstacles 2-6 m before
# random UAVs' goals (scenes 2-3's obstacles stand 1.7-5 m from goals, where the random fields have
# almost none, and most of the trainer's own scene 2-3 obstacle hits are 2.6-5 m from the goal):
#   cacda-crl-goal
# and the one of 2026-12-17, a copy of that one at 6.55 M samples resumed with --goal-obstacles 6, whose
# rest is a new stage "..._goal6" with six goal obstacles per reset instead of three (stopped at 6.80 M):
#   cacda-crl-goal6
# and a second copy at 6.55 M samples resumed with --sigma 0.15 (the same three goal obstacles), whose rest
# is a new stage "..._sigma0.15" exploring with sigma 0.15 instead of 0.3 (ours: the paper fixes one sigma):
#   cacda-crl-sigma
# and the one of 2026-12-18, a copy of cacda-crl-sigma at 7.36 M samples resumed with --clearance 2 as well,
# whose rest is a new stage "..._clear2" whose reward also shapes the approach to the nearest obstacle
# within 2 m as eq. 9 shapes the approach to a neighbour (ours: the paper's eq. 9 shapes neighbours only):
#   cacda-crl-clear
# and the one of 2026-12-18, a second copy of cacda-crl-sigma at 7.36 M samples resumed with --proximity 0.1
# 1.5 as well, whose rest is a new stage "..._prox0.1-1.5" whose reward also charges every step within
# 1.5 m of an obstacle, 0.1 at contact falling linearly to 0 at 1.5 m (ours; not refunded on leaving):
#   cacda-crl-prox
# and the one of 2026-12-21, a third copy of cacda-crl-sigma at 7.36 M samples resumed with --t-max 32000
# --eval-every 2 (the sigma stage's options otherwise), whose rest is a new stage "..._tmax32000" that
# collects four times Table 2's T_max per update, so that each KL-bounded step follows a less noisy
# gradient (in-loop evaluations every 64 000 samples, as every 8 iterations of 8000):
#   cacda-crl-batch
# and the one of 2026-12-21, a second copy of cacda-crl-goal at 6.55 M samples (sigma 0.3) resumed with
# --gae-lambda 0.5 (the goal stage's options otherwise), whose rest is a new stage "..._lam0.5" whose
# advantages trust the critic more (Table 2's lambda 0.95: one batch's policy gradient agrees with another's
# at cosine 0.12 there, 0.38 with lambda 0.5; grad_noise_crl-goal-lam0.5.md):
#   cacda-crl-lam
# 2026-12-21: cacda-crl-lam's stage, its critic fitted with Adam's step 1e-4 instead of Table 2's 1e-3
# (--critic-lr 1e-4; at 1e-3 the critic explains 0.84 of a batch's return variance in sample but 0.39 of the
# next batch's, at 1e-4 0.62 / 0.50, critic_fit_drl-lam.md), the stage before's beta and Adam moments carried
# (--carry-optimizer):
#   cacda-crl-lrv
# 2026-12-21: cacda-crl-lrv's stage with the critic's step 3e-4, between Table 2's 1e-3 and 2026-12-21's 1e-4
# (1e-4 raised DRL's logged explained variance 0.42 -> 0.53 but lowered CRL's 0.58 -> 0.33), beta and Adam
# moments carried:
#   cacda-crl-lrv3
# 2026-12-22: cacda-crl-lam's λ stage again to iteration 945 (7,587,280 samples: the shipped actor, whose full
# training state no committed checkpoint holds; the run's resume is exact, so the same iterations come back),
# then the rest as a new stage with one random moving disc per field (--moving-obstacles 1; scene 2's moving
# cylinder gives 1.0 of the shipped actor's 1.7 UAV-obstacle events per bench trial and 1.0 of 1.5 in the
# trainer, obstacle_hits_lrv3-945.md), beta and Adam moments carried:
#   MOVERS=0 STOP=945 bash experiments/train/run_curriculum.sh 9000000 cacda-crl-mover1   (to iteration 945)
#   THREADS=2 bash experiments/train/run_curriculum.sh 9030000 cacda-crl-mover1  (the mover stage, two torch
#   threads: this run has the machine to itself; a resume must keep them)
# 2026-12-22: cacda-crl-lam's λ stage again to iteration 945 (on a CPU without native bfloat16 this resume ran
# in float32 before --precision auto kept a run's recorded precision, so its 927-945 are a float32
# continuation), then the rest as a new stage whose random fields put their obstacles about places uniform over
# the disc the UAVs cross (--scatter-obstacles), beta and Adam moments carried:
#   SCATTER=0 STOP=945 bash experiments/train/run_curriculum.sh 9000000 cacda-crl-scatter   (to iteration 945)
#   THREADS=2 bash experiments/train/run_curriculum.sh 9030000 cacda-crl-scatter  (the scatter stage; a resume
#   must keep the two threads)
# 2026-12-22: cacda-crl-mover1 (the shipped CRL's run, from its checkpoint at the end of its mover stage) with
# the neighbour observed within 5 m (--comm-range 5: a farther nearest neighbour is seen at 5 m in its own
# direction; experiments/transfer_gap/neighbour_range.md), beta and Adam moments carried, in float32 (the run
# recorded bfloat16, which this CPU lacks natively):
#   THREADS=2 PRECISION=fp32 bash experiments/train/run_curriculum.sh 9030000 cacda-crl-comm5
# 2026-12-22: cacda-crl-mover1 (from its checkpoint at the end of its mover stage) with a quarter of the UAVs
# of every reset started 1-5 m from their goals at a random bearing and heading (--goal-starts 0.25: the
# shipped actors circle such goals, experiments/transfer_gap/goal_capture_shipped.md), beta and Adam moments
# carried, in float32:
#   THREADS=2 PRECISION=fp32 bash experiments/train/run_curriculum.sh 9030000 cacda-crl-gstart
# 2026-12-23: the same from cacda-crl-mover1's checkpoint, with each goal also observed at least 3 m away
# (--goal-floor 3: a nearer goal is seen at 3 m in its own direction; experiments/transfer_gap/goal_floor.md),
# beta and Adam moments carried, in float32:
#   THREADS=2 PRECISION=fp32 bash experiments/train/run_curriculum.sh 9030000 cacda-crl-gfloor
# 2026-12-23: the shipped cacda-crl-gstart (stopped for time at 8.93 M) in a copy, its stage on to DRL's
# and PPO-NC's 9.05 M budget:
#   THREADS=2 PRECISION=fp32 bash experiments/train/run_curriculum.sh 9050000 cacda-crl-gstart-eq
#   bash experiments/train/run_curriculum.sh [BUDGET] [RUN ...]
#     (default 3000000 and the 2026-12-17 run)
set -euo pipefail
cd "$(dirname "$0")/../.."
BUDGET=${1:-3000000}
shift || true
RUNS=${*:-cacda-crl-rehearse-sparse}
export OMP_WAIT_POLICY=PASSIVE
# 2026-12-17's stage: the random field, 1 of the 8 environments rehearsing sparse crossings
FIELD="--rotate-layout --shift-layout 5 --random-obstacles --stage2-rehearsal 1 --rehearsal-scale 0.33 1"
FIELD="$FIELD --rehearsal-uavs 4 12"
# 2026-12-17's (the shipped actor's): that field with three goal obstacles, exploring with sigma 0.15
SIGMA_STAGE="$FIELD --goal-obstacles 3 --sigma 0.15"
# 2026-12-22's goal-start stage (the shipped actor's), on the mover stage's field
GSTART="$FIELD --goal-obstacles 3 --gae-lambda 0.5 --moving-obstacles 1 --goal-starts 0.25"
for r in $RUNS; do
  base=""
  case $r in
    cacda-crl-scale) extra="" ;;
    cacda-crl-rehearse) extra="--stage2-rehearsal 2" ;;
    cacda-crl-scale-rotate) extra="--rotate-layout" ;;
    cacda-crl-rehearse-rotate) extra="--stage2-rehearsal 2 --rotate-layout" ;;
    cacda-crl-scale-shift) extra="--rotate-layout --shift-layout 5" ;;
    cacda-crl-rehearse-shift) extra="--stage2-rehearsal 2 --rotate-layout --shift-layout 5" ;;
    cacda-crl-scale-randobst) extra="--rotate-layout --shift-layout 5 --random-obstacles"
      base=cacda-crl-scale-shift ;;
    cacda-crl-rehearse-moving)
      extra="--rotate-layout --shift-layout 5 --random-obstacles --moving-obstacles 2 --stage2-rehearsal 3"
      extra="$extra --rehearsal-scale 0.4 1"
      base=cacda-crl-scale-randobst ;;
    cacda-crl-rehearse-sparse)
      extra="--rotate-layout --shift-layout 5 --random-obstacles --stage2-rehearsal 3 --rehearsal-scale 0.33 1"
      extra="$extra --rehearsal-uavs 4 12"
      base=cacda-crl-scale-randobst ;;
    cacda-crl-rehearse1-sparse) extra="$FIELD"; base=cacda-crl-rehearse-sparse ;;
    cacda-crl-goal) extra="$FIELD --goal-obstacles 3"; base=cacda-crl-rehearse1-sparse ;;
    cacda-crl-goal6) extra="$FIELD --goal-obstacles 6"; base=cacda-crl-goal ;;
    cacda-crl-sigma) extra="$SIGMA_STAGE"; base=cacda-crl-goal ;;
    cacda-crl-clear) extra="$SIGMA_STAGE --clearance 2"; base=cacda-crl-sigma ;;
    cacda-crl-prox) extra="$SIGMA_STAGE --proximity 0.1 1.5"; base=cacda-crl-sigma ;;
    cacda-crl-batch) extra="$SIGMA_STAGE --t-max 32000 --eval-every 2"; base=cacda-crl-sigma ;;
    cacda-crl-lam) extra="$FIELD --goal-obstacles 3 --gae-lambda 0.5"; base=cacda-crl-goal ;;
    cacda-crl-lrv) extra="$FIELD --goal-obstacles 3 --gae-lambda 0.5 --critic-lr 1e-4 --carry-optimizer"
      base=cacda-crl-lam ;;
    cacda-crl-lrv3) extra="$FIELD --goal-obstacles 3 --gae-lambda 0.5 --critic-lr 3e-4 --carry-optimizer"
      base=cacda-crl-lrv ;;
    cacda-crl-mover1) extra="$FIELD --goal-obstacles 3 --gae-lambda 0.5"
      if [ "${MOVERS:-1}" != 0 ]; then extra="$extra --moving-obstacles 1 --carry-optimizer"; fi
      base=cacda-crl-lam ;;
    cacda-crl-scatter) extra="$FIELD --goal-obstacles 3 --gae-lambda 0.5"
      if [ "${SCATTER:-1}" != 0 ]; then extra="$extra --scatter-obstacles --carry-optimizer"; fi
      base=cacda-crl-lam ;;
    cacda-crl-comm5)
      extra="$FIELD --goal-obstacles 3 --gae-lambda 0.5 --moving-obstacles 1 --comm-range 5 --carry-optimizer"
      base=cacda-crl-mover1 ;;
    cacda-crl-gstart) extra="$GSTART --carry-optimizer"; base=cacda-crl-mover1 ;;
    cacda-crl-gstart-eq) extra="$GSTART --carry-optimizer"; base=cacda-crl-gstart ;;
    cacda-crl-gfloor) extra="$GSTART --goal-floor 3 --carry-optimizer"; base=cacda-crl-mover1 ;;
    *) echo "error: unknown run '$r' (cacda-crl-scale, cacda-crl-rehearse, either with -rotate or -shift," \
         "cacda-crl-scale-randobst, cacda-crl-rehearse-moving, cacda-crl-rehearse-sparse," \
         "cacda-crl-rehearse1-sparse, cacda-crl-goal, cacda-crl-goal6, cacda-crl-sigma, cacda-crl-clear," \
         "cacda-crl-prox, cacda-crl-batch, cacda-crl-lam, cacda-crl-lrv, cacda-crl-lrv3, cacda-crl-mover1," \
         "cacda-crl-scatter, cacda-crl-comm5, cacda-crl-gstart, cacda-crl-gstart-eq or cacda-crl-gfloor)" >&2
       exit 2 ;;
  esac
  out=experiments/train/$r
  if [ -n "$base" ] && [ ! -f "$out/checkpoint.pt" ]; then  # a continuation of $base in its own folder
    mkdir -p "$out"
    cp experiments/train/"$base"/{checkpoint.pt,config.json,metrics.jsonl} experiments/train/"$base"/policy*.pt "$out"/
    # the base's last selection, so that its choice stays a candidate of the continuation's
    if [ -f experiments/train/"$base"/selection.json ]; then cp experiments/train/"$base"/selection.json "$out"/; fi
    # the base's snapshots too, so that train.select sees every candidate of the run's lineage
    if [ -d experiments/train/"$base"/snapshots ]; then cp -r experiments/train/"$base"/snapshots "$out"/; fi
    # snapshots are not committed: the base's committed selected actor stands in for its chosen snapshot
    python experiments/train/keep_selected.py experiments/train/"$base" "$out"
  fi
  mkdir -p "$out"
  resume=""
  [ -f "$out/checkpoint.pt" ] && resume="--resume"
  # shellcheck disable=SC2086
  nohup nice -n 10 python -m cacda_bench.train cacda-crl --budget "$BUDGET" --stage1-scale 0.33 1.0 $extra \
    --motion world_lag --visibility ring --out "$out" --threads "${THREADS:-1}" --checkpoint-minutes 5 --snapshots \
    --quiet $resume ${STOP:+--stop-at-iteration "$STOP"} ${PRECISION:+--precision "$PRECISION"} > "$out/train.log" 2>&1 &
  echo "$r: pid $! -> $out (log: $out/train.log)"
done
