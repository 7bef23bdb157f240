"""Summaries of an experiment directory: per algorithm, mean and bootstrap 95% CI over seeds."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from cra_lang.experiments.config import ExperimentConfig
from cra_lang.experiments.results import atomic_write_json, load_curve


def _mean_or_none(values: list) -> float | None:
    vals = [v for v in values if v is not None]
    return float(np.mean(vals)) if vals else None


def summarize(config: ExperimentConfig, out: Path, n_resamples: int = 10_000) -> dict:
    """Writes <algo>/summary.json and summary.json; corrupt curve files are skipped (warned)."""
    result: dict[str, Any] = {}
    for algo in config.algos:
        curves = [c for s in config.run_seeds()
                  if (c := load_curve(out, algo, s)) is not None]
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


SWEEP_COLUMNS = ("runs", "solved_runs", "steps_to_solve", "steps_to_solve_low",
                 "steps_to_solve_high", "final_success", "final_success_low",
                 "final_success_high", "auc")


def _sweep_row(point: dict[str, int], algo: str, s: dict[str, Any]) -> dict[str, Any]:
    st, fs = s["steps_to_solve"], s["final_success"]
    return {**point, "algo": algo, "runs": s["runs"], "solved_runs": s["solved_runs"],
            "steps_to_solve": st["mean"], "steps_to_solve_low": st["low"],
            "steps_to_solve_high": st["high"], "final_success": fs["mean"],
            "final_success_low": fs["low"], "final_success_high": fs["high"],
            "auc": s["auc"]["mean"]}


def write_sweep_summary(out: Path, rows: list[tuple[dict[str, int], str, dict[str, Any]]]
                        ) -> str:
    """The table of a parameter sweep (one row per point and algorithm), written to
    OUT/sweep.csv and OUT/sweep.json; returns it as aligned text for the terminal.

    Each point's own summary.json (in OUT/NAME=V/) keeps the full bootstrap intervals; this
    is the one view across points that a sweep is run for.
    """
    import csv

    names = list(dict.fromkeys(k for point, _, _ in rows for k in point))
    table = [_sweep_row(point, algo, s) for point, algo, s in rows]
    header = [*names, "algo", *SWEEP_COLUMNS]
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "sweep.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=header)
        w.writeheader()
        w.writerows(table)
    atomic_write_json(out / "sweep.json", {"parameters": names, "rows": table})
    shown = [*names, "algo", "solved_runs", "runs", "steps_to_solve", "final_success", "auc"]
    cells = [[_cell(r[c]) for c in shown] for r in table]
    widths = [max(len(c), *(len(row[i]) for row in cells)) for i, c in enumerate(shown)]
    lines = ["  ".join(c.rjust(w) for c, w in zip(shown, widths, strict=True))]
    lines += ["  ".join(v.rjust(w) for v, w in zip(row, widths, strict=True)) for row in cells]
    return "\n".join(lines) + "\n"


def _cell(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.0f}" if abs(v) >= 100 else f"{v:.2f}"
    return str(v)
