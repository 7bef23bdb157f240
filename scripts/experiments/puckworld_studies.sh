#!/usr/bin/env bash
# Issue 13, part 3 (prepared, NOT yet run): the thesis's function-approximation studies on
# PuckWorld (Figures 4.13/4.14, 5.3/5.4, 6.7/6.8, 7.3/7.4) with the deep lockstep trainer.
# DQN, CRM-DQN, CDQN(β=4), CDQN+RS on the sparse and the dense spec, under the thesis presets
# (A.3 sparse / A.4 dense) and under puck-tuned; 10 seeds each (one lockstep chunk per worker,
# `--engine auto`), greedy evaluation every 10k steps (10 episodes), bootstrap CIs in
# summary.json, one plot per study.  HCRA-DQN and HRM-DQN run on the SB3 path (one process per
# seed: the lockstep trainer does not cover the option layer yet) and are far slower.
# The scripted controller's success rate is the ceiling (docs/deep.md).
# Usage: scripts/experiments/puckworld_studies.sh [SEEDS] [STEPS] [WORKERS] [DEVICE]
# Results: docs/results/puckworld/studies/<preset>_<spec>/
set -euo pipefail
cd "$(dirname "$0")/../.."
SEEDS=${1:-10}
STEPS=${2:-1000000}
WORKERS=${3:-2}
DEVICE=${4:-auto}
FLAT=dqn,crm-dqn,cdqn,cdqn+rs
HIER=hcra-dqn,hrm-dqn
OUT=docs/results/puckworld/studies
mkdir -p "$OUT"
study() {  # SPEC PRESET ALGOS
  local spec=specs/puckworld/t1t2t3_$1.cra dir="$OUT/$2_$1"
  .venv/bin/cra train "$spec" --env PuckWorld-v0 --algo "$3" --preset "$2" --steps "$STEPS" \
    --seeds "$SEEDS" --eval-every 10000 --eval-episodes 10 --workers "$WORKERS" \
    --device "$DEVICE" --quiet --out "$dir" --resume
  .venv/bin/cra plot "$dir" --out "$dir/success.png"
}
for spec in sparse dense; do
  thesis=a3-sparse
  [ "$spec" = dense ] && thesis=a4-dense
  for preset in "$thesis" puck-tuned; do
    study "$spec" "$preset" "$FLAT"
  done
done
# the hierarchical ones last (SB3 path, one process per seed)
for spec in sparse dense; do
  study "$spec" puck-tuned "$HIER"
done
.venv/bin/python - <<'PY' > "$OUT/controller.json"
import json
from cra_lang import load_machine
from cra_lang.envs.puckworld_controller import run_controller
print(json.dumps({s: run_controller(load_machine(f"specs/puckworld/t1t2t3_{s}.cra"),
                                    list(range(10_000, 10_100)))
                  for s in ("sparse", "dense")}, indent=1))
PY
