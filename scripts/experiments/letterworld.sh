#!/usr/bin/env bash
# Experiment 2: A^N B C^N in LetterWorld (N ~ U{1,3}), thesis preset (Table A.1), 100,000 steps.
# Usage: [OUT=DIR] [ENGINE=auto|lockstep|process] [WORKERS=N] \
#        scripts/experiments/letterworld.sh [SEEDS] [ALGOS] [markov]
#   results in docs/results/letterworld, or with "markov" docs/results/letterworld_markov (the
#   diagnostic Markov-observation variant, LetterWorldMarkov-v0; the committed results used
#   the earlier id letterworld_markov:LetterWorldMarkov-v0, so rerun into a fresh directory).
#   The committed 20-seed directories were run one process per seed (ENGINE=process); the
#   100-seed study (docs/results/letterworld_100) ran in the lockstep engine (ENGINE=auto),
#   whose random streams differ, so the two kinds of run do not share a directory.
#   LetterWorldMarkov-v0 at 100 seeds (docs/results/letterworld_markov_100, QL/CQL/HCRA/HRM):
#   OUT=docs/results/letterworld_markov_100 ENGINE=auto WORKERS=2 \
#     scripts/experiments/letterworld.sh 100 ql,cql,hcra,hrm markov
set -euo pipefail
cd "$(dirname "$0")/../.."
SEEDS=${1:-20}
ALGOS=${2:-ql,cql,crm,cql+rs,crm+rs,hcra,hrm,hcra+rs,hrm+rs}
ENV=LetterWorld-v0
DEFAULT_OUT=docs/results/letterworld
if [ "${3:-}" = markov ]; then
  ENV=LetterWorldMarkov-v0
  DEFAULT_OUT=docs/results/letterworld_markov
fi
OUT=${OUT:-$DEFAULT_OUT}
.venv/bin/cra train specs/letterworld/anbcn.cra --env "$ENV" --algo "$ALGOS" \
  --preset thesis-letterworld --steps 100000 --seeds "$SEEDS" --workers "${WORKERS:-1}" --engine "${ENGINE:-process}" \
  --quiet \
  --out "$OUT" --resume
.venv/bin/cra plot "$OUT" --out "$OUT/success.png"
