#!/usr/bin/env bash
# Issue 29, part 2: the learner levers on the dense PuckWorld task, each changed ONE at a time
# from puck-best (CDQN): action repeat k = 4 (with gamma 0.95 and 0.99 per env step), n-step
# returns n = 3, both, and the counter encodings (thermometer, one-hot); PPO (SB3, no
# counterfactuals) as the outside reference.  3 seeds x 100,000 env steps per cell, greedy
# evaluation every 5,000 env steps over 10 episodes, as the barrier study.
# Usage: scripts/experiments/puckworld_levers.sh [CELL...]   (default: every round-1 cell, in
#   order; round 2: STEPS=200000 OUT=docs/results/puckworld/levers2 ... puckworld_levers.sh k4_thermo ...)
#   env: STEPS (100000), SEEDS (3), OUT (docs/results/puckworld/levers), PY (.venv/bin/python)
# Table: python scripts/experiments/puckworld_search_table.py --markdown $OUT/*
set -euo pipefail
cd "$(dirname "$0")/../.."
SEEDS=${SEEDS:-3}
STEPS=${STEPS:-100000}
PY=${PY:-.venv/bin/python}
OUT=${OUT:-docs/results/puckworld/levers}
SPEC=${SPEC:-t1t2t3_dense}
mkdir -p "$OUT"
declare -A CELLS=(  # algo preset extra-flags
  [k4]="cdqn puck-best --set action_repeat=4"
  [k4_gamma0.99]="cdqn puck-best --set action_repeat=4 --set gamma=0.99"
  [nstep3]="cdqn puck-best --set n_step=3"
  [k4_nstep3]="cdqn puck-best --set action_repeat=4 --set n_step=3"
  [thermometer]="cdqn puck-best --set counter_encoding=thermometer"
  [onehot]="cdqn puck-best --set counter_encoding=onehot"
  [ppo]="ppo sb3-ppo --engine process"
  # round 2, from the two levers that helped alone (k = 4 and the thermometer code)
  [k4_thermo]="cdqn puck-best --set action_repeat=4 --set counter_encoding=thermometer"
  [k4_thermo_tui1000]="cdqn puck-best --set action_repeat=4 --set counter_encoding=thermometer --set target_update_interval=1000"
  [k4_thermo_double]="cdqn puck-best --set action_repeat=4 --set counter_encoding=thermometer --set double_q=1"
  [k4_thermo_net256]="cdqn puck-best --set action_repeat=4 --set counter_encoding=thermometer --set net_arch=256,256"
  [k4_thermo_lr3e-4]="cdqn puck-best --set action_repeat=4 --set counter_encoding=thermometer --set learning_rate=3e-4"
  [k4_thermo_rs0.01]="cdqn+rs puck-best --set action_repeat=4 --set counter_encoding=thermometer --set omega=0.01"
  [k4_thermo_rs0.001]="cdqn+rs puck-best --set action_repeat=4 --set counter_encoding=thermometer --set omega=0.001"
  [one_target_k4_thermo]="cdqn puck-best --set action_repeat=4 --set counter_encoding=thermometer SPEC=t1_dense"
  [k4_thermo_vel]="cdqn puck-best --set action_repeat=4 --set counter_encoding=thermometer --env-arg target_velocity=true"
)
ORDER=(k4 k4_nstep3 nstep3 k4_gamma0.99 thermometer onehot ppo)
ROUND2=(k4_thermo k4_thermo_tui1000 k4_thermo_double k4_thermo_net256 k4_thermo_lr3e-4
        k4_thermo_vel k4_thermo_rs0.01 k4_thermo_rs0.001)
for cell in "${@:-${ORDER[@]}}"; do
  [ -n "${CELLS[$cell]+x}" ] || { echo "unknown cell $cell (one of: ${ORDER[*]})" >&2; exit 2; }
  read -r algo preset extra <<< "${CELLS[$cell]}"
  spec=$SPEC
  if [[ $extra == *"SPEC="* ]]; then spec=${extra##*SPEC=}; extra=${extra%SPEC=*}; fi
  engine=(--engine lockstep)
  [[ $extra == *"--engine"* ]] && engine=()
  # shellcheck disable=SC2086  # extra holds flags
  nice -n 10 "$PY" -m cra_lang.cli train "specs/puckworld/$spec.cra" --env PuckWorld-v0 \
    --algo "$algo" --preset "$preset" --steps "$STEPS" --seeds "$SEEDS" "${engine[@]}" \
    --workers 1 --eval-every 5000 --eval-episodes 10 --quiet --out "$OUT/$cell" --resume $extra
  "$PY" scripts/experiments/puckworld_search_table.py "$OUT/$cell"
done
