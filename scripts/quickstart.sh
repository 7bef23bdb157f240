#!/usr/bin/env bash
# Install cra-lang into .venv and run the main job on a shipped default: check and compile the
# A^N B C^N spec, then train Counterfactual Q-learning against plain Q-learning on LetterWorld
# (5 seeds each, greedy evaluation), print the comparison with bootstrap 95% CIs, and plot it.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e ".[rl,analysis]"
SPEC=specs/letterworld/anbcn.cra
OUT=runs/quickstart
.venv/bin/cra check "$SPEC"
.venv/bin/cra compile "$SPEC"
.venv/bin/cra train "$SPEC" --env LetterWorld-v0 --algo cql --algo ql --steps 30000 --seeds 5 \
    --out "$OUT" --resume
.venv/bin/cra plot "$OUT" --out "$OUT/curves.png"
echo "summary: $OUT/summary.json   plot: $OUT/curves.png"
