#!/usr/bin/env bash
# Experiment 3: the OfficeWorld counting task (mail_coffee.cra in OfficeWorldMail-v0), nine
# algorithms.  Usage: scripts/experiments/officeworld_mail.sh [SEEDS] [STEPS] [PRESET] [EVERY]
# rm_horizon=60 bounds the emulating RM (CRM, HRM) and the potentials (+RS): it is longer than
# the optimal episodes (33/39/45 steps for M = 1/2/3 mail), so the RM agrees with the CRA on
# every trace a greedy policy needs; the RM's states are configurations reachable within 60
# machine steps (1,919), and the 93 transitions leaving configurations first reached at depth 60
# become self-loops.  OfficeWorldMail hands out at most M <= 3 mail, so the counters never
# exceed 3 and no episode reaches those boundary configurations (they need counters ~ 30).
set -euo pipefail
cd "$(dirname "$0")/../.."
SEEDS=${1:-5}
STEPS=${2:-200000}
PRESET=${3:-reward-machines}
EVERY=${4:-10000}
OUT=docs/results/officeworld_mail_$PRESET
.venv/bin/cra train specs/officeworld/mail_coffee.cra --env OfficeWorldMail-v0 \
  --algo ql,cql,hcra,cql+rs,hcra+rs,hrm,crm,crm+rs,hrm+rs --preset "$PRESET" \
  --set rm_horizon=60 --steps "$STEPS" --seeds "$SEEDS" --eval-every "$EVERY" \
  --eval-episodes 3 --workers 1 --quiet --out "$OUT" --resume
.venv/bin/cra plot "$OUT" --out "$OUT/success.png"
.venv/bin/python scripts/experiments/officeworld_optimal.py specs/officeworld/mail_coffee.cra \
  --mail 1 --mail 2 --mail 3 > "$OUT/optimal_lengths.json"
# RS-CRA with the thesis's γ = 1 (Table A.2; Section 6.3.1): with γ < 1 a negative potential pays
# (1 - γ)|Φ| for every step spent in place, which the reward_machines preset's γ = 0.9 does.
RS_OUT=${OUT}_rs_gamma1
.venv/bin/cra train specs/officeworld/mail_coffee.cra --env OfficeWorldMail-v0 \
  --algo cql+rs,hcra+rs --preset "$PRESET" --set rm_horizon=60 --set gamma=1 \
  --set shaping_gamma=1 --steps "$STEPS" --seeds "$SEEDS" --eval-every "$EVERY" \
  --eval-episodes 3 --workers 1 --quiet --out "$RS_OUT" --resume
.venv/bin/cra plot "$RS_OUT" --out "$RS_OUT/success.png"
