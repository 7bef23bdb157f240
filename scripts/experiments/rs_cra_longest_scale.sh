#!/usr/bin/env bash
# Issue 15: does the longest-path potential's scale matter?  cql+rs-longest on
# LetterWorldMarkov-v0 (thesis preset, 100,000 steps, lockstep engine) with the potential's
# horizon (rm_horizon; default the spec's 100) and ω changed one at a time.  On anbcn the
# longest reading gives Φ(u0, 0) = −(2H − 1), the B bonus ≈ 2H, the A bonus +1, all times ω.
# Usage: [PY=python] [SEEDS=20] scripts/experiments/rs_cra_longest_scale.sh
# Results: docs/results/rs_cra_longest/scale/<variant>/ and scale/table.md; the H = 100, ω = 1
# baseline is seeds 0..SEEDS-1 of docs/results/rs_cra_longest/letterworld_markov.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
SEEDS=${SEEDS:-20}
ROOT=docs/results/rs_cra_longest/scale
for variant in rm_horizon=20 rm_horizon=200 omega=0.005 omega=0.1; do
  echo "$(date -u +%FT%TZ) $variant (load: $(cut -d' ' -f1-3 /proc/loadavg))"
  nice -n 10 "$PY" -m cra_lang.cli train specs/letterworld/anbcn.cra --env LetterWorldMarkov-v0 \
    --algo cql+rs-longest --preset thesis-letterworld --set "$variant" --steps 100000 \
    --seeds "$SEEDS" --engine lockstep --workers 1 --quiet --out "$ROOT/$variant" --resume
  "$PY" scripts/experiments/table.py "$ROOT/$variant" --no-speed > "$ROOT/$variant/table.md"
done
