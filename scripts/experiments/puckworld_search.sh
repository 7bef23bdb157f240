#!/usr/bin/env bash
# Issue 13, part 2: a small search for a PuckWorld setup under which CDQN learns, with the deep
# lockstep trainer, 3 seeds per point (one process, stacked networks), greedy evaluation every
# 5,000 steps over 10 episodes.  Every point starts from the thesis preset of its spec (a4-dense,
# Table A.4; a3-sparse on the sparse spec) and changes only what its name says; docs/deep.md ("Searching for a PuckWorld setup that learns")
# has the space, the budget and the outcome.
# Usage: scripts/experiments/puckworld_search.sh [POINT...]   (default: every point, in order)
#   POINT: <spec>_tui<N>_lr<X>[_norm][,<key>=<value>...], e.g. dense_tui250_lr1e-3_norm or
#   dense_tui250_lr1e-3_norm,net_arch=256,256 (a list value keeps its commas)
#   (_norm: obs_normalize=box, the ground observation's Box bounds mapped to [-1, 1])
#   env: STEPS (30000), SEEDS (3), OUT (docs/results/puckworld/search), PY (.venv/bin/python; the interpreter with cra_lang installed)
# Points run one after another; to use both cores, start two invocations with disjoint points.
# Results: docs/results/puckworld/search/<point>/ (summary.json: final greedy success with CIs)
set -euo pipefail
cd "$(dirname "$0")/../.."
SEEDS=${SEEDS:-3}
STEPS=${STEPS:-30000}
PY=${PY:-.venv/bin/python}
OUT=${OUT:-docs/results/puckworld/search}
mkdir -p "$OUT"
run() {  # NAME SPEC SET...   (SPEC: a file name under specs/puckworld/ without .cra)
  local name=$1 spec=specs/puckworld/$2.cra preset=a4-dense
  [[ $2 == *sparse* ]] && preset=a3-sparse  # A.3 and A.4 hold the same values; the name differs
  shift 2
  local sets=()
  for kv in "$@"; do sets+=(--set "$kv"); done
  nice -n 10 "$PY" -m cra_lang.cli train "$spec" --env PuckWorld-v0 --algo cdqn \
    --preset "$preset" --steps "$STEPS" --seeds "$SEEDS" --engine lockstep --workers 1 \
    --eval-every 5000 --eval-episodes 10 --quiet --out "$OUT/$name" --resume "${sets[@]}"
}
point() {  # NAME = <spec>_tui<N>_lr<X>[_norm][,<key>=<value>...]: spec t1t2t3_<spec>.cra, its
  # thesis preset with target_update_interval N, learning_rate X, obs_normalize=box with _norm,
  # and any further field overrides
  local re='^(dense|dense_fail100|dense_avoid|sparse)_tui([0-9]+)_lr([0-9.e-]+)(_norm)?(,.*)?$'
  [[ $1 =~ $re ]] || { echo "unknown point $1" >&2; exit 2; }
  local spec=${BASH_REMATCH[1]} tui=${BASH_REMATCH[2]} lr=${BASH_REMATCH[3]}
  local norm=${BASH_REMATCH[4]} more=${BASH_REMATCH[5]}
  local sets=("target_update_interval=$tui" "learning_rate=$lr")
  [ -n "$norm" ] && sets+=("obs_normalize=box")
  # extras split at the commas that start a new key=, so a list value (net_arch=256,256) stays
  [ -n "$more" ] && while IFS= read -r kv; do sets+=("$kv"); done \
    < <(printf '%s\n' "${more#,}" | sed -E 's/,([a-z_]+=)/\n\1/g')
  run "$1" "t1t2t3_$spec" "${sets[@]}"
}
# the grid on the dense spec, then the failure penalty and the sparse spec at the grid's best
ALL=(dense_tui1000_lr1e-3 dense_tui1000_lr3e-4 dense_tui250_lr1e-3 dense_tui250_lr3e-4
     dense_fail100_tui1000_lr1e-3 sparse_tui1000_lr1e-3)
for p in "${@:-${ALL[@]}}"; do
  point "$p"
  "$PY" scripts/experiments/puckworld_search_table.py "$OUT/$p"
done
