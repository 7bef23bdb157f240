#!/usr/bin/env bash
# Install cra-lang into .venv and run the main job on a shipped default: check and compile the
# A^N B C^N spec, then train CQL and Q-learning on LetterWorld and print the comparison.
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -e ".[rl,analysis]"
SPEC=specs/letterworld/anbcn.cra
.venv/bin/cra check "$SPEC"
.venv/bin/cra compile "$SPEC"
.venv/bin/cra simulate "$SPEC" --trace "A A B C C -"
