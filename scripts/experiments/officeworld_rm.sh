#!/usr/bin/env bash
# Experiment 1: the four OfficeWorld reward-machine tasks, reward_machines tabular preset.
# Usage: scripts/experiments/officeworld_rm.sh [SEEDS] [STEPS]  (results in docs/results/officeworld_rm)
set -euo pipefail
cd "$(dirname "$0")/../.."
SEEDS=${1:-10}
STEPS=${2:-100000}
for task in rm_t1_coffee rm_t2_mail rm_t3_coffee_mail rm_t4_patrol; do
  OUT=docs/results/officeworld_rm/$task
  .venv/bin/cra train specs/officeworld/$task.cra --env OfficeWorld-v0 \
    --algo ql,ql+rs,crm,crm+rs,hrm --preset reward-machines --steps "$STEPS" --seeds "$SEEDS" \
    --eval-every 2000 --eval-episodes 2 --workers 2 --quiet --out "$OUT" --resume
  .venv/bin/cra plot "$OUT" --out "$OUT/success.png"
done
.venv/bin/python scripts/experiments/officeworld_optimal.py specs/officeworld/rm_t*.cra \
  > docs/results/officeworld_rm/optimal_lengths.json
