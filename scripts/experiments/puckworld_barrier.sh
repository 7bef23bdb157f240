#!/usr/bin/env bash
# Issue 29, part 1: locate the barrier.  CDQN under puck-best (the best setting of issue 13's
# search) on the dense PuckWorld task, varying ONE property of the task per cell: the enemy
# (off / half speed), the targets (static / half speed), the tracking count N (1, 3; 10 is the
# task), the tracking radius (x1.5), the failure on a target not yet due (off: the lenient
# reading), one target instead of three (the first phase alone), and the observation: the
# targets' velocities (hidden state otherwise) observed.  3 seeds x 100,000 steps per
# cell, greedy evaluation every 5,000 steps over 10 episodes, deep lockstep trainer.
# Usage: scripts/experiments/puckworld_barrier.sh [CELL...]   (default: every cell, in order)
#   env: STEPS (100000), SEEDS (3), OUT (docs/results/puckworld/barrier), PY (.venv/bin/python)
# Table: python scripts/experiments/puckworld_search_table.py --markdown $OUT/*
set -euo pipefail
cd "$(dirname "$0")/../.."
SEEDS=${SEEDS:-3}
STEPS=${STEPS:-100000}
PY=${PY:-.venv/bin/python}
OUT=${OUT:-docs/results/puckworld/barrier}
mkdir -p "$OUT"
declare -A CELLS=(
  [base]="t1t2t3_dense"
  [enemy_off]="t1t2t3_dense_noenemy"
  [enemy_slow]="t1t2t3_dense --env-arg enemy_speed=0.001"
  [targets_static]="t1t2t3_dense --env-arg target_speed=0"
  [targets_slow]="t1t2t3_dense --env-arg target_speed=0.5"
  [n1]="t1t2t3_dense_n --param N=1"
  [n3]="t1t2t3_dense_n --param N=3"
  [radius15]="t1t2t3_dense --env-arg track_radius=0.15"
  [lenient]="t1t2t3_dense_lenient"
  [one_target]="t1_dense"
  [target_velocity]="t1t2t3_dense --env-arg target_velocity=true"
)
ORDER=(base lenient one_target enemy_off targets_static n1 n3 radius15 enemy_slow targets_slow
       target_velocity)
for cell in "${@:-${ORDER[@]}}"; do
  [ -n "${CELLS[$cell]+x}" ] || { echo "unknown cell $cell (one of: ${ORDER[*]})" >&2; exit 2; }
  read -r spec extra <<< "${CELLS[$cell]}"
  # shellcheck disable=SC2086  # extra holds flags
  nice -n 10 "$PY" -m cra_lang.cli train "specs/puckworld/$spec.cra" --env PuckWorld-v0 \
    --algo cdqn --preset puck-best --steps "$STEPS" --seeds "$SEEDS" --engine lockstep \
    --workers 1 --eval-every 5000 --eval-episodes 10 --quiet --out "$OUT/$cell" --resume $extra
  "$PY" scripts/experiments/puckworld_search_table.py "$OUT/$cell"
done
