"""Table of the rm_horizon / ω runs of rs_cra_longest_scale.sh (issue 15), from the raw curves.

Each row: cql+rs-longest with one setting changed, and the H = 100, ω = 1 baseline (and CQL)
on the same seeds from docs/results/rs_cra_longest/letterworld_markov.  Steps to solve is a
mean with a bootstrap 95% CI over seeds (unsolved runs counted as the budget); "same as
baseline" counts seeds whose steps to solve equals the baseline's exactly.
Usage: python scripts/experiments/rs_cra_longest_scale_table.py [ROOT]
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from cra_lang.experiments.config import ExperimentConfig
from cra_lang.experiments.results import load_curve
from cra_lang.experiments.stats import bootstrap_ci


def steps(folder: Path, algo: str) -> dict[int, float]:
    config = ExperimentConfig.from_dict(json.loads((folder / "config.json").read_text()))
    out = {}
    for s in config.run_seeds():
        c = load_curve(folder, algo, s)
        if c is not None:
            out[s] = config.steps if c["steps_to_solve"] is None else c["steps_to_solve"]
    return out


def row(name: str, st: dict[int, float], base: dict[int, float]) -> str:
    ci = bootstrap_ci(list(st.values())).to_dict()
    solved = sum(v < 100000 for v in st.values())
    same = sum(st[s] == base.get(s) for s in st)
    return (f"| {name} | {solved}/{len(st)} | {ci['mean']:,.0f} [{ci['low']:,.0f}, "
            f"{ci['high']:,.0f}] | {same}/{len(st)} |")


def main() -> int:
    root = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("docs/results/rs_cra_longest")
    markov = root / "letterworld_markov"
    variants = sorted(p for p in (root / "scale").iterdir()
                      if (p / "config.json").exists() and steps(p, "cql+rs-longest"))
    seeds = set.intersection(*(set(steps(v, "cql+rs-longest")) for v in variants))
    base = {s: v for s, v in steps(markov, "cql+rs-longest").items() if s in seeds}
    cql = {s: v for s, v in steps(markov, "cql").items() if s in seeds}
    lines = ["| cql+rs-longest setting | solved | steps to solve | same as baseline |",
             "|---|---|---|---|", row("rm_horizon = 100, ω = 1 (baseline)", base, base)]
    for v in variants:
        st = {s: x for s, x in steps(v, "cql+rs-longest").items() if s in seeds}
        lines.append(row(v.name.replace("=", " = "), st, base))
    lines.append(row("cql (no shaping)", cql, base))
    text = "\n".join(lines) + "\n"
    (root / "scale" / "table.md").write_text(text, encoding="utf-8")
    print(text, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
