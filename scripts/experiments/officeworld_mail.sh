#!/usr/bin/env bash
# Experiment 3: the OfficeWorld counting task (mail_coffee.cra in OfficeWorldMail-v0), in the
# lockstep engine (many seeds per process), chunked and resumable.
#
# Usage: [PY=python] [OUT=DIR] [PRESET=thesis-officeworld|reward-machines] [STEPS=N] [EVERY=N]
#        [ALGOS=a,b,...] [CHUNK=20] [WORKERS=1] [RS_GAMMA1=0|1] \
#        scripts/experiments/officeworld_mail.sh [SEEDS]
#
# Seeds 0..SEEDS-1 are run CHUNK at a time: one `cra train --seeds K --resume` per K = CHUNK,
# 2*CHUNK, ..., SEEDS, so an interrupted study keeps every finished chunk (the lockstep engine
# writes a chunk's curves when the chunk ends; its seed k is the same alone or in any batch).
# Defaults: the thesis preset (Table A.2, 10^6 steps, evaluation every 20,000 steps x 3 episodes)
# into docs/results/officeworld_mail_thesis_lockstep.  The committed process-engine folders
# (docs/results/officeworld_mail_{thesis-officeworld,reward-machines}{,_rs_gamma1}) were made by
# the earlier version of this script (one process per seed, --workers 1) and are left as they are.
#
# rm_horizon=60 bounds the emulating RM (CRM, HRM) and the potentials (+RS): it is longer than
# the optimal episodes (33/39/45 steps for M = 1/2/3 mail), so the RM agrees with the CRA on
# every trace a greedy policy needs; the RM's states are configurations reachable within 60
# machine steps (1,919), and the 93 transitions leaving configurations first reached at depth 60
# become self-loops.  OfficeWorldMail hands out at most M <= 3 mail, so the counters never
# exceed 3 and no episode reaches those boundary configurations (they need counters ~ 30).
#
# The committed issue-15 / issue-11-study-3 runs (docs/results.md, section 3), one worker each:
#   ALGOS=cql,cql+rs-longest,cql+rs CHUNK=40 scripts/experiments/officeworld_mail.sh 40
#   ALGOS=hcra+rs-longest,hcra+rs,hcra CHUNK=20 scripts/experiments/officeworld_mail.sh 20
#     (stopped after hcra+rs-longest: the deadline)
#   ALGOS=hcra CHUNK=100 scripts/experiments/officeworld_mail.sh 100, then ALGOS=hcra+rs (same);
#     hcra+rs-longest seeds 20-99 as one `cra train ... --seed 20 --seeds 80` beside it, copied in
#   OUT=docs/results/officeworld_mail_thesis_lockstep_20 ALGOS=ql CHUNK=20 ... 20, then ALGOS=ql+rs,
#     hrm, hrm+rs, crm and crm+rs the same way (crm+rs in a scratch folder beside crm, copied in)
#   PRESET=reward-machines ALGOS=ql,cql,hcra,cql+rs,hcra+rs CHUNK=100 ... 100 (100 seeds), then
#   PRESET=reward-machines ALGOS=hrm,hrm+rs,crm,crm+rs CHUNK=20 ... 100 (stopped after 40 seeds)
# The brief's full study (flat algorithms at 100 seeds, the rest at 20):
#   ALGOS=cql,cql+rs,cql+rs-longest CHUNK=20 scripts/experiments/officeworld_mail.sh 100
#   ALGOS=hcra,hcra+rs,hcra+rs-longest,ql,ql+rs,hrm,hrm+rs scripts/experiments/officeworld_mail.sh 20
# The engine's per-step overhead dominates below ~100 seeds (20,000 steps: 10.0 CPU s at 10 seeds,
# 11.9 at 40), so larger chunks are cheaper per seed; smaller ones lose less when interrupted.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
SEEDS=${1:-20}
PRESET=${PRESET:-thesis-officeworld}
if [ "$PRESET" = thesis-officeworld ]; then
  STEPS=${STEPS:-1000000}; EVERY=${EVERY:-20000}
  OUT=${OUT:-docs/results/officeworld_mail_thesis_lockstep}
else
  STEPS=${STEPS:-200000}; EVERY=${EVERY:-10000}
  OUT=${OUT:-docs/results/officeworld_mail_${PRESET}_lockstep}
fi
ALGOS=${ALGOS:-cql,cql+rs,cql+rs-longest,hcra,hcra+rs,hcra+rs-longest,ql,ql+rs,hrm,hrm+rs}
CHUNK=${CHUNK:-20}
WORKERS=${WORKERS:-1}
cra() { nice -n 10 "$PY" -m cra_lang.cli "$@"; }

train() {  # $1 output folder, then extra flags; seeds grow CHUNK at a time, each step resumable
  local out=$1 k
  shift
  for ((k = CHUNK < SEEDS ? CHUNK : SEEDS; ; k += CHUNK)); do
    ((k > SEEDS)) && k=$SEEDS
    echo "$(date -u +%FT%TZ) $ALGOS seeds 0-$((k - 1)) -> $out (load: $(cut -d' ' -f1-3 /proc/loadavg))"
    cra train specs/officeworld/mail_coffee.cra --env OfficeWorldMail-v0 --algo "$ALGOS" \
      --preset "$PRESET" --set rm_horizon=60 "$@" --steps "$STEPS" --seeds "$k" \
      --eval-every "$EVERY" --eval-episodes 3 --engine lockstep --workers "$WORKERS" \
      --quiet --out "$out" --resume
    ((k >= SEEDS)) && break
  done
  cra plot "$out" --out "$out/success.png"
  "$PY" scripts/experiments/table.py "$out" --no-speed > "$out/table.md"
}

train "$OUT"
"$PY" scripts/experiments/officeworld_optimal.py specs/officeworld/mail_coffee.cra \
  --mail 1 --mail 2 --mail 3 > "$OUT/optimal_lengths.json"
# RS-CRA with the thesis's gamma = 1 under the reward_machines preset (Table A.2's gamma for
# RS-CRA; Section 6.3.1): with gamma < 1 a negative potential pays (1 - gamma)|phi| for every
# step spent in place, which the reward_machines preset's gamma = 0.9 does.
if [ "${RS_GAMMA1:-0}" = 1 ]; then
  ALGOS=cql+rs,hcra+rs train "${OUT}_rs_gamma1" --set gamma=1 --set shaping_gamma=1
fi
