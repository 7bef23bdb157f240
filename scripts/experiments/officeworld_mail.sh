#!/usr/bin/env bash
# Experiment 3: the OfficeWorld counting task (mail_coffee.cra in OfficeWorldMail-v0).
# Usage: scripts/experiments/officeworld_mail.sh [SEEDS] [STEPS] [PRESET]
# rm_horizon=12 bounds the emulating RM / potentials (CRM, HRM, +RS): with M <= 3 items no
# episode's counters exceed 4, and horizon 1000 would make the emulating RM too large.
set -euo pipefail
cd "$(dirname "$0")/../.."
SEEDS=${1:-5}
STEPS=${2:-200000}
PRESET=${3:-reward-machines}
OUT=docs/results/officeworld_mail_$PRESET
.venv/bin/cra train specs/officeworld/mail_coffee.cra --env OfficeWorldMail-v0 \
  --algo ql,cql,crm,hcra,hrm,cql+rs,crm+rs,hcra+rs,hrm+rs --preset "$PRESET" --set rm_horizon=12 \
  --steps "$STEPS" --seeds "$SEEDS" --eval-every 5000 --eval-episodes 3 --workers 2 --quiet \
  --out "$OUT" --resume
.venv/bin/cra plot "$OUT" --out "$OUT/success.png"
