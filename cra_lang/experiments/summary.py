"""Summaries of an experiment directory: per algorithm, mean and bootstrap 95% CI over seeds."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from cra_lang.experiments.config import ExperimentConfig
from cra_lang.experiments.results import atomic_write_json, curve_path, read_curve


def _mean_or_none(values: list) -> float | None:
    vals = [v for v in values if v is not None]
    return float(np.mean(vals)) if vals else None


def summarize(config: ExperimentConfig, out: Path, n_resamples: int = 10_000) -> dict:
    """Writes <algo>/summary.json and summary.json; corrupt curve files are skipped (warned)."""
    result: dict[str, Any] = {}
    for algo in config.algos:
        curves = [c for s in config.run_seeds()
                  if (c := read_curve(curve_path(out, algo, s))) is not None]
        if not curves:
            continue
        summary = summarize_algo(algo, curves, config.steps, n_resamples)
        atomic_write_json(out / algo / "summary.json", summary)
        result[algo] = summary
    atomic_write_json(out / "summary.json", result)
    return result


def summarize_algo(algo: str, curves: list[dict[str, Any]], budget: int,
                   n_resamples: int) -> dict[str, Any]:
    """The headline metrics of one algorithm's runs (unsolved runs count as the budget)."""
    from cra_lang.experiments.stats import bootstrap_ci

    solved = [c["steps_to_solve"] for c in curves if c["steps_to_solve"] is not None]
    censored = [c["steps_to_solve"] if c["steps_to_solve"] is not None else budget
                for c in curves]
    return {
        "algo": algo, "runs": len(curves), "solved_runs": len(solved),
        "steps_to_solve": bootstrap_ci(censored, n_resamples).to_dict(),
        "steps_to_solve_note": "unsolved runs count as the full budget (censored)",
        "steps_to_solve_solved_only": (bootstrap_ci(solved, n_resamples).to_dict()
                                       if solved else None),
        "final_success": bootstrap_ci([c["final_success"] for c in curves],
                                      n_resamples).to_dict(),
        "auc": bootstrap_ci([c["auc"] for c in curves], n_resamples).to_dict(),
        "steps_per_second": _mean_or_none([c["steps_per_second"] for c in curves]),
        "configurations": _mean_or_none([c["agent"].get("configurations") for c in curves]),
        "q_bytes": _mean_or_none([c["agent"].get("q_bytes") for c in curves]),
    }
