"""Markdown table of greedy *progress* per algorithm of one `cra train` directory.

Progress (`cra_lang.rl.deep.evaluation.greedy_episodes`) counts the steps on which the machine
configuration changed to a non-rejecting one, so a task that no seed completes yet still shows
how far the greedy policies get; `table.py` reports success, which is 0 there.  Recomputed from
the raw curves (95% bootstrap CIs over seeds).
Usage: .venv/bin/python scripts/experiments/progress_table.py DIR
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from cra_lang.experiments.results import algo_curves
from cra_lang.experiments.stats import bootstrap_ci


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("dir", type=Path)
    args = ap.parse_args()
    algos = json.loads((args.dir / "config.json").read_text())["algos"]
    print("| algo | runs | final progress | peak progress (each seed's best evaluation) |")
    print("|---|---|---|---|")
    for algo in algos:
        runs = algo_curves(args.dir, algo)
        if not runs:
            continue
        cols = ([r["progress"][-1] for r in runs], [max(r["progress"]) for r in runs])
        cells = [f"{i.mean:.2f} [{i.low:.2f}, {i.high:.2f}]" for i in map(bootstrap_ci, cols)]
        print(f"| {algo} | {len(runs)} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
