#!/usr/bin/env bash
# Experiment 1: the four OfficeWorld reward-machine tasks, reward_machines tabular preset
# (QL, QL+RS, CRM, CRM+RS, HRM).  Also the published fall-off quirk: the same RMs imported with
# `cra import-rm --published-fall-off-reward` (falling off the RM pays the reward of the state's
# transition into a terminal), judged by the same true task (reaching the goal state).
# Usage: [OUT=DIR] [ENGINE=auto|lockstep|process] [WORKERS=N] [ALGOS=a,b] [EXTRA="--set k=v"] \
#        scripts/experiments/officeworld_rm.sh [SEEDS] [STEPS] [QUIRK_SEEDS]
# Results: $OUT/<task> (default docs/results/officeworld_rm), and with QUIRK_SEEDS > 0
# docs/results/officeworld_rm_quirk/<task>.  The committed 10-seed directories ran one process
# per seed (ENGINE=process); the 100-seed study (docs/results/officeworld_rm_100) ran in the
# lockstep engine (ENGINE=auto), whose random streams differ, so the two kinds of run do not
# share a directory.
set -euo pipefail
cd "$(dirname "$0")/../.."
SEEDS=${1:-10}
STEPS=${2:-100000}
QUIRK_SEEDS=${3:-5}
ALGOS=${ALGOS:-ql,ql+rs,crm,crm+rs,hrm}
OUT=${OUT:-docs/results/officeworld_rm}
train() {  # SPEC OUT SEEDS
  # shellcheck disable=SC2086  # EXTRA is a list of flags
  .venv/bin/cra train "$1" --env OfficeWorld-v0 --algo "$ALGOS" --preset reward-machines \
    --steps "$STEPS" --seeds "$3" --eval-every 1000 --eval-episodes 2 \
    --workers "${WORKERS:-1}" --engine "${ENGINE:-process}" ${EXTRA:-} --quiet \
    --out "$2" --resume
  .venv/bin/cra plot "$2" --out "$2/success.png"
}
mkdir -p "$OUT"
.venv/bin/python scripts/experiments/officeworld_optimal.py specs/officeworld/rm_t*.cra \
  > "$OUT/optimal_lengths.json"
for n in ${TASKS:-1 2 3 4}; do
  spec=$(ls specs/officeworld/rm_t${n}_*.cra)
  task=$(basename "$spec" .cra)
  train "$spec" "$OUT/$task" "$SEEDS"
done
[ "$QUIRK_SEEDS" -gt 0 ] || exit 0
mkdir -p docs/results/officeworld_rm_quirk/specs
for n in 1 2 3 4; do
  spec=$(ls specs/officeworld/rm_t${n}_*.cra)
  task=$(basename "$spec" .cra)
  src=$(sed -n 's/^# Imported from \(.*\)$/\1/p' "$spec" | head -1)  # not always t$n.txt
  quirk=docs/results/officeworld_rm_quirk/specs/${task}_quirk.cra
  .venv/bin/cra import-rm "$src" --published-fall-off-reward \
    --exclusive --propositions abcdefgn --horizon 1000 --name "${task}_quirk" -o "$quirk"
  train "$quirk" "docs/results/officeworld_rm_quirk/$task" "$QUIRK_SEEDS"
done
