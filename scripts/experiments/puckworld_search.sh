#!/usr/bin/env bash
# Issue 13, part 2 (prepared; not completed in the session that wrote it, see docs/deep.md):
# a small search for a PuckWorld setup under which CDQN learns, with the deep lockstep trainer,
# >= 3 seeds per point.  Axes: target_update_interval x learning_rate on the dense spec (the
# failure penalty is the spec's -10; a spec variant with -100 is the next axis), plus the
# sparse spec at the best point.  Each point is one `cra train` experiment (3 seeds in lockstep).
# Usage: scripts/experiments/puckworld_search.sh [SEEDS] [STEPS] [WORKERS]
# Results: docs/results/puckworld/search/<point>/ (summary.json: final greedy success with CIs)
set -euo pipefail
cd "$(dirname "$0")/../.."
SEEDS=${1:-3}
STEPS=${2:-100000}
WORKERS=${3:-1}
OUT=docs/results/puckworld/search
mkdir -p "$OUT"
point() {  # NAME SPEC SET...
  local name=$1 spec=specs/puckworld/t1t2t3_$2.cra
  shift 2
  local sets=()
  for kv in "$@"; do sets+=(--set "$kv"); done
  nice -n 10 .venv/bin/cra train "$spec" --env PuckWorld-v0 --algo cdqn --preset a4-dense \
    --steps "$STEPS" --seeds "$SEEDS" --eval-every 10000 --eval-episodes 10 \
    --workers "$WORKERS" --quiet --out "$OUT/$name" --resume "${sets[@]}"
}
for tui in 10000 1000 250; do
  for lr in 0.0001 0.001; do
    point "dense_tui${tui}_lr${lr}" dense "target_update_interval=$tui" "learning_rate=$lr"
  done
done
point sparse_tui1000_lr0.001 sparse target_update_interval=1000 learning_rate=0.001
.venv/bin/python - <<'PY'
import json, pathlib
for d in sorted(pathlib.Path("docs/results/puckworld/search").iterdir()):
    s = json.loads((d / "summary.json").read_text())["cdqn"]["final_success"]
    print(f"{d.name:28s} final greedy success {s['mean']:.2f} [{s['low']:.2f}, {s['high']:.2f}]")
PY
