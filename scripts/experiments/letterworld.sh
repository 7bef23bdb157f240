#!/usr/bin/env bash
# Experiment 2: A^N B C^N in LetterWorld (N ~ U{1,3}), thesis preset (Table A.1), 100,000 steps.
# Usage: scripts/experiments/letterworld.sh [SEEDS] [ALGOS] [markov]
#   results in docs/results/letterworld, or with "markov" docs/results/letterworld_markov (the
#   diagnostic Markov-observation variant, LetterWorldMarkov-v0; the committed results used
#   the earlier id letterworld_markov:LetterWorldMarkov-v0, so rerun into a fresh directory)
set -euo pipefail
cd "$(dirname "$0")/../.."
SEEDS=${1:-20}
ALGOS=${2:-ql,cql,crm,cql+rs,crm+rs,hcra,hrm,hcra+rs,hrm+rs}
ENV=LetterWorld-v0
OUT=docs/results/letterworld
if [ "${3:-}" = markov ]; then
  ENV=LetterWorldMarkov-v0
  OUT=docs/results/letterworld_markov
fi
.venv/bin/cra train specs/letterworld/anbcn.cra --env "$ENV" --algo "$ALGOS" \
  --preset thesis-letterworld --steps 100000 --seeds "$SEEDS" --workers 1 --quiet \
  --out "$OUT" --resume
.venv/bin/cra plot "$OUT" --out "$OUT/success.png"
