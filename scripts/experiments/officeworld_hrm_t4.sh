#!/usr/bin/env bash
# Issue 11: HRM on OfficeWorld t4 (patrol) against reward_machines' own HRM.  Each reading of
# HRM as its own directory, reward_machines preset, 20 seeds, lockstep engine, steps to the
# optimal (30-step) policy by table.py --optimal 30.  ε is fixed (0.1) in this preset, so the
# budget does not change learning (the "default" row ran 60,000 steps, the others 40,000).
# "preset" is the reward_machines preset as shipped since the fix (HRM as its hrm.py).
# Usage: scripts/experiments/officeworld_hrm_t4.sh [SEEDS] [STEPS]
set -euo pipefail
cd "$(dirname "$0")/../.."
SEEDS=${1:-20}
STEPS=${2:-40000}
OUT=docs/results/officeworld_rm_hrm_t4
OLD="--set eager_options=0 --set reject_options=1 --set r_minus=-1 --set high_lr=none"
run() {  # NAME FLAGS...
  local name=$1; shift
  .venv/bin/cra train specs/officeworld/rm_t4_patrol.cra --env OfficeWorld-v0 --algo hrm \
    --preset reward-machines --steps "$STEPS" --seeds "$SEEDS" --eval-every 1000 \
    --eval-episodes 2 --workers 1 --engine lockstep --quiet --out "$OUT/$name" --resume "$@"
  .venv/bin/python scripts/experiments/table.py "$OUT/$name" --optimal 30 --no-speed \
    > "$OUT/$name/table.md"
}
# shellcheck disable=SC2086  # OLD is a list of flags
run default $OLD
# shellcheck disable=SC2086
run rm_all $OLD --set reject_options=0 --set r_minus=0 --set high_lr=0.1
# shellcheck disable=SC2086
run eager $OLD --set eager_options=1
run preset
