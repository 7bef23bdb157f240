#!/usr/bin/env bash
# Study 4: sample efficiency against N.  A^N B C^N in LetterWorld-v0 with N fixed per run
# (--env-arg n_min=N --env-arg n_max=N; the env's own U{n_min, n_max}), thesis preset
# (Table A.1), QL, CQL, CRM, HCRA.  Then one plot of steps-to-solve against N.
# Usage: [OUT=DIR] [ENGINE=auto] [WORKERS=N] [ALGOS=a,b] [NS="1 2 3 4 5"] \
#        scripts/experiments/letterworld_n.sh [SEEDS] [STEPS]
# Results: $OUT/N<k> (default docs/results/letterworld_n), $OUT/steps_to_solve.png, $OUT/table.md
set -euo pipefail
cd "$(dirname "$0")/../.."
SEEDS=${1:-100}
STEPS=${2:-100000}
ALGOS=${ALGOS:-ql,cql,crm,hcra}
OUT=${OUT:-docs/results/letterworld_n}
for n in ${NS:-1 2 3 4 5}; do
  .venv/bin/cra train specs/letterworld/anbcn.cra --env LetterWorld-v0 \
    --env-arg n_min="$n" --env-arg n_max="$n" --algo "$ALGOS" --preset thesis-letterworld \
    --steps "$STEPS" --seeds "$SEEDS" --workers "${WORKERS:-1}" --engine "${ENGINE:-auto}" \
    --quiet --out "$OUT/N$n" --resume
done
.venv/bin/python scripts/experiments/letterworld_n_plot.py "$OUT"
