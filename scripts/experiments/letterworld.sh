#!/usr/bin/env bash
# Experiment 2: A^N B C^N in LetterWorld (N ~ U{1,3}), thesis preset (Table A.1), 100,000 steps.
# Usage: scripts/experiments/letterworld.sh [SEEDS] [ALGOS]   (results in docs/results/letterworld)
set -euo pipefail
cd "$(dirname "$0")/../.."
SEEDS=${1:-20}
ALGOS=${2:-ql,cql,crm,hcra,hrm,cql+rs,crm+rs,hcra+rs,hrm+rs}
OUT=${3:-docs/results/letterworld}
.venv/bin/cra train specs/letterworld/anbcn.cra --env LetterWorld-v0 --algo "$ALGOS" \
  --preset thesis-letterworld --steps 100000 --seeds "$SEEDS" --workers 2 --quiet \
  --out "$OUT" --resume
.venv/bin/cra plot "$OUT" --out "$OUT/success.png"
