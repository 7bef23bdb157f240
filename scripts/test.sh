#!/usr/bin/env bash
# Install everything the tests need into .venv (from this repo's own files) and run them.
# torch is pinned first to the CPU build 2.13.0 so that nothing pulls a multi-GB CUDA build.
# The suite runs on every core (pytest-xdist); `pytest -m "not slow"` is the quick loop.
# Extra arguments go to pytest (e.g. `bash scripts/test.sh -m "not slow"`).
set -euo pipefail
cd "$(dirname "$0")/.."
PY=${PYTHON:-python3}
bash scripts/system_packages.sh
[ -x .venv/bin/python ] || "$PY" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q "torch==2.13.0"
.venv/bin/python -m pip install -q -e ".[all,test]"
# a real TextMate engine for the editor grammar's test (tests/lsp/test_textmate.py), where npm is
if command -v npm >/dev/null 2>&1; then
    npm install --silent --no-audit --no-fund --prefix .venv/node \
        vscode-textmate@9.4 vscode-oniguruma@2.0 >/dev/null 2>&1 \
        || echo "note: npm could not install vscode-textmate; its test will skip"
    export NODE_PATH="$PWD/.venv/node/node_modules${NODE_PATH:+:$NODE_PATH}"
fi
.venv/bin/ruff check .
.venv/bin/cra fmt --check specs  # every shipped spec is in canonical form (a diff if not)
.venv/bin/python -m pytest -q -p no:cacheprovider -n auto --dist worksteal "$@"
