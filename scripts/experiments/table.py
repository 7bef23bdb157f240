"""Markdown results table of one `cra train` directory (the rows of docs/results.md).

Reads DIR/config.json and the curves, so the table is recomputed from raw data, never typed in.
With --optimal L it adds steps-to-optimal (Experiment 1: the greedy policy completes the task in
the BFS-optimal L steps on every later evaluation) and writes DIR/optimal.json.
With --no-speed it leaves out steps/s (the lockstep engine's per-seed figure is the chunk's
wall time shared by its seeds, not one seed's speed).
Usage: .venv/bin/python scripts/experiments/table.py DIR [--optimal L] [--no-speed]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from cra_lang.experiments.config import ExperimentConfig
from cra_lang.experiments.results import atomic_write_json, load_curve
from cra_lang.experiments.stats import bootstrap_ci
from cra_lang.rl.evaluation import steps_to_optimal


def fmt(iv: dict, digits: int = 0) -> str:
    f = f"{{:.{digits}f}}"
    return f"{f.format(iv['mean'])} [{f.format(iv['low'])}, {f.format(iv['high'])}]"


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("dir", type=Path)
    ap.add_argument("--optimal", type=float, default=None)
    ap.add_argument("--no-speed", action="store_true")
    args = ap.parse_args()
    config = ExperimentConfig.from_dict(json.loads((args.dir / "config.json").read_text()))
    head = ["algo", "runs", "solved", "steps to solve (censored)", "solved only",
            "final success", "final return", "AUC"] + ([] if args.no_speed else ["steps/s"])
    if args.optimal is not None:
        head += [f"steps to optimal ({args.optimal:g})", "optimal runs"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    extra: dict[str, dict] = {}
    for algo in config.algos:
        curves = [c for s in config.run_seeds()
                  if (c := load_curve(args.dir, algo, s)) is not None]
        if not curves:
            continue
        sts = [c["steps_to_solve"] for c in curves]
        solved = [s for s in sts if s is not None]
        row = [algo, str(len(curves)), str(len(solved)),
               fmt(bootstrap_ci([config.steps if s is None else s for s in sts]).to_dict()),
               fmt(bootstrap_ci(solved).to_dict()) if solved else "-",
               fmt(bootstrap_ci([c["final_success"] for c in curves]).to_dict(), 2),
               fmt(bootstrap_ci([c["eval_return"][-1] for c in curves]).to_dict(), 2),
               fmt(bootstrap_ci([c["auc"] for c in curves]).to_dict(), 3)]
        if not args.no_speed:
            row.append(f"{sum(c['steps_per_second'] for c in curves) / len(curves):.0f}")
        if args.optimal is not None:
            sto = [steps_to_optimal(c["steps"], c["success"], c["eval_success_length"],
                                    args.optimal) for c in curves]
            hit = [s for s in sto if s is not None]
            ci = bootstrap_ci([config.steps if s is None else s for s in sto]).to_dict()
            row += [fmt(ci), f"{len(hit)}/{len(curves)}"]
            extra[algo] = {"optimal_length": args.optimal, "steps_to_optimal": ci,
                           "note": "runs never optimal count as the full budget",
                           "optimal_runs": len(hit), "runs": len(curves),
                           "per_seed": sto}
        print("| " + " | ".join(row) + " |")
    if extra:
        atomic_write_json(args.dir / "optimal.json", extra)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
