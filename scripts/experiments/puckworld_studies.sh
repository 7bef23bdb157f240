#!/usr/bin/env bash
# Issue 13, part 3: the thesis's function-approximation studies on PuckWorld (Figures 4.13/4.14,
# 5.3/5.4, 6.7/6.8) with the deep lockstep trainer: DQN, CRM-DQN, CDQN(beta=4), CDQN+RS,
# HCRA-DQN, HRM-DQN on one spec under one preset, SEEDS seeds (one lockstep chunk per
# algorithm with WORKERS=1), greedy evaluation every EVAL steps over 10 episodes, bootstrap CIs
# in summary.json, one plot per study.  The
# algorithms run one after another in one process; to use both cores, start one invocation per
# spec.  Always --resume: a finished algorithm is kept, an interrupted one runs again.
# Usage: scripts/experiments/puckworld_studies.sh SPEC PRESET
#   SPEC: t1t2t3_dense | t1t2t3_sparse | t1t2t3_dense_fail100 (specs/puckworld/SPEC.cra)
#   env: SEEDS (3), STEPS (100000), EVAL (10000), WORKERS (1), DEVICE (auto),
#        ALGOS (dqn,crm-dqn,cdqn,cdqn+rs,hcra-dqn,hrm-dqn), ENGINE (lockstep), PY (.venv/bin/python),
#        SETS ("key=value ..." preset overrides, each passed as --set, e.g.
#        "target_update_interval=250 learning_rate=1e-3 obs_normalize=box"),
#        NAME (the folder; default PRESET_SPEC: give one whenever SETS is set, since a folder's
#        experiment identity includes the overrides and --resume refuses a different one)
# HCRA-DQN and HRM-DQN run in the lockstep trainer too (rl/deep/lockstep_options.py) and are in
# the default list.
# Results: docs/results/puckworld/studies/<NAME>/ (+ success.png, return.png).  A study whose
# preset and overrides equal a search point's may start from a copy of that point's folder
# (same experiment identity): --resume then adds the other algorithms next to its CDQN runs.
set -euo pipefail
cd "$(dirname "$0")/../.."
SPEC=$1
PRESET=$2
SEEDS=${SEEDS:-3}
STEPS=${STEPS:-100000}
EVAL=${EVAL:-10000}
WORKERS=${WORKERS:-1}
DEVICE=${DEVICE:-auto}
ENGINE=${ENGINE:-lockstep}
ALGOS=${ALGOS:-dqn,crm-dqn,cdqn,cdqn+rs,hcra-dqn,hrm-dqn}
PY=${PY:-.venv/bin/python}
SETS=${SETS:-}
DIR=docs/results/puckworld/studies/${NAME:-${PRESET}_${SPEC}}
sets=()
for kv in $SETS; do sets+=(--set "$kv"); done
mkdir -p "$DIR"
for algo in ${ALGOS//,/ }; do  # one algorithm at a time, so each finished one is on disk
  nice -n 10 "$PY" -m cra_lang.cli train "specs/puckworld/$SPEC.cra" --env PuckWorld-v0 \
    --algo "$algo" --preset "$PRESET" --steps "$STEPS" --seeds "$SEEDS" --eval-every "$EVAL" \
    --eval-episodes 10 --workers "$WORKERS" --engine "$ENGINE" --device "$DEVICE" --quiet \
    --out "$DIR" --resume ${sets[@]+"${sets[@]}"}
  title="$SPEC in PuckWorld-v0 ($PRESET${SETS:+ + $SETS}, $STEPS steps)"
  "$PY" -m cra_lang.cli plot "$DIR" --title "$title" --out "$DIR/success.png"
  "$PY" -m cra_lang.cli plot "$DIR" --title "$title" --metric eval_return --out "$DIR/return.png"
  "$PY" scripts/experiments/puckworld_search_table.py "$DIR"
done
