#!/usr/bin/env bash
# Issue 15: RS-CRA's two readings side by side, lockstep engine, thesis presets.
#   rs-cra          Algorithm 8 as printed: shortest path over the shifted weights (cql+rs, hcra+rs)
#   rs-cra-longest  the text's "longest simple path" over the same shifted weights
#                   (cql+rs-longest, hcra+rs-longest; cra_lang/analysis/potentials.py)
# against CQL and HCRA, on LetterWorld-v0, LetterWorldMarkov-v0 (Table A.1, 100,000 steps) and
# OfficeWorldMail-v0 (Table A.2, rm_horizon=60 as in officeworld_mail.sh).
# Usage: [PY=python] [SEEDS=100] [MAIL_SEEDS=20] [MAIL_STEPS=1000000] [WORKERS=1] \
#        [ONLY=lw|markov|mail] scripts/experiments/rs_cra_longest.sh
# OfficeWorldMail runs through scripts/experiments/officeworld_mail.sh (lockstep engine, seeds
# added 20 at a time with --resume) into docs/results/officeworld_mail_thesis_lockstep; the
# committed study: MAIL_SEEDS=20 for all six, then the flat three to MAIL_SEEDS=100:
#   ALGOS=cql,cql+rs,cql+rs-longest MAIL_SEEDS=100 ONLY=mail scripts/experiments/rs_cra_longest.sh
# Results: docs/results/rs_cra_longest/{letterworld,letterworld_markov,officeworld_mail}/,
# then scripts/experiments/rs_cra_longest_summary.py writes summary.csv/summary.json and plots.
# What the committed folders hold (docs/results.md, section 4): not every run of this script
# finished by the sprint's deadline; LetterWorld-v0's cql+rs/hcra/hcra+rs and OfficeWorldMail's
# 3-seed cql/cql+rs/hcra/hcra+rs were copied from docs/results/letterworld_100 and
# docs/results/officeworld_mail_thesis-officeworld (identical settings; cql rerun bit-identical).
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
SEEDS=${SEEDS:-100}
MAIL_SEEDS=${MAIL_SEEDS:-20}
MAIL_STEPS=${MAIL_STEPS:-1000000}
ALGOS=${ALGOS:-cql,cql+rs,cql+rs-longest,hcra,hcra+rs,hcra+rs-longest}
ROOT=docs/results/rs_cra_longest
cra() { nice -n 10 "$PY" -m cra_lang.cli "$@"; }

lw() {  # $1 env id, $2 output folder
  cra train specs/letterworld/anbcn.cra --env "$1" --algo "$ALGOS" \
    --preset thesis-letterworld --steps 100000 --seeds "$SEEDS" --engine lockstep \
    --workers 1 --quiet --out "$ROOT/$2" --resume
  cra plot "$ROOT/$2" --out "$ROOT/$2/success.png"
}

mail() {  # the lockstep, chunked, resumable OfficeWorldMail study (officeworld_mail.sh)
  PY="$PY" ALGOS="$ALGOS" WORKERS="${WORKERS:-1}" STEPS="$MAIL_STEPS" \
    scripts/experiments/officeworld_mail.sh "$MAIL_SEEDS"
}

case "${ONLY:-all}" in
  lw) lw LetterWorld-v0 letterworld ;;
  markov) lw LetterWorldMarkov-v0 letterworld_markov ;;
  mail) mail ;;
  all) lw LetterWorld-v0 letterworld; lw LetterWorldMarkov-v0 letterworld_markov; mail ;;
esac
"$PY" scripts/experiments/rs_cra_longest_summary.py "$ROOT" \
  officeworld_mail=docs/results/officeworld_mail_thesis_lockstep
