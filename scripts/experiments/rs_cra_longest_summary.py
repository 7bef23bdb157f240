"""Summary of the RS-CRA readings study (issue 15): one table over the three environments.

Reads every ROOT/<env>/config.json and the raw curves (nothing typed in) and writes
ROOT/summary.json, ROOT/summary.csv and ROOT/table.md: per (environment, algorithm) the runs,
solved runs, steps to solve (unsolved counted as the budget) and solved-only, each a mean with a
bootstrap 95% CI over seeds, final greedy success, AUC, and the paired comparison with CQL on
the same seeds (in how many the algorithm solved strictly sooner / later).
Usage: python scripts/experiments/rs_cra_longest_summary.py [ROOT] [NAME=DIR ...]
  NAME=DIR reads environment NAME (one of ENVS) from DIR instead of ROOT/NAME, e.g.
  officeworld_mail=docs/results/officeworld_mail_thesis_lockstep (the 20/100-seed lockstep
  study of OfficeWorldMail; ROOT/officeworld_mail holds the 3-seed process-engine runs).
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

from cra_lang.experiments.config import ExperimentConfig
from cra_lang.experiments.results import atomic_write_json, load_curve, study_curves
from cra_lang.experiments.stats import bootstrap_ci

ENVS = ("letterworld", "letterworld_markov", "officeworld_mail")
# The study's algorithms, in table order.  A folder's curves are read for each of these that has
# seed files, whether or not its config.json lists it: runs copied from an earlier identical
# experiment (same spec, env, preset, engine, budget, evaluation) sit beside the new ones.
ALGOS = ("cql", "cql+rs", "cql+rs-longest", "hcra", "hcra+rs", "hcra+rs-longest")


def _ci(values) -> dict | None:
    return bootstrap_ci(values).to_dict() if len(values) else None


def _fmt(iv: dict | None, digits: int = 0) -> str:
    if iv is None:
        return "-"
    f = f"{{:,.{digits}f}}"
    return f"{f.format(iv['mean'])} [{f.format(iv['low'])}, {f.format(iv['high'])}]"


def _curves(root: Path, config: ExperimentConfig, algo: str) -> dict[int, dict]:
    out = {}
    for s in config.run_seeds():
        c = load_curve(root, algo, s)
        if c is not None:
            out[s] = c
    return out


def env_rows(folder: Path) -> list[dict]:
    config = ExperimentConfig.from_dict(json.loads((folder / "config.json").read_text()))
    budget = config.steps
    packed = {a for a, _ in study_curves(folder)}
    algos = [a for a in ALGOS if (folder / a).is_dir() or a in packed]
    runs = {a: _curves(folder, config, a) for a in algos}  # read once: runs may still land
    censored = {a: {s: (budget if c["steps_to_solve"] is None else c["steps_to_solve"])
                    for s, c in cs.items()} for a, cs in runs.items()}
    rows = []
    for algo in algos:
        curves = runs[algo]
        if not curves:
            continue
        sts = [c["steps_to_solve"] for c in curves.values()]
        solved = [s for s in sts if s is not None]
        base = censored.get("cql", {})
        pairs = [(censored[algo][s], base[s]) for s in curves if s in base]
        rows.append({
            "env": config.env_id, "folder": folder.name, "algo": algo, "steps": budget,
            "runs": len(curves), "solved": len(solved),
            "steps_to_solve": _ci([budget if s is None else s for s in sts]),
            "steps_to_solve_solved_only": _ci(solved),
            "final_success": _ci([c["final_success"] for c in curves.values()]),
            "auc": _ci([c["auc"] for c in curves.values()]),
            "paired_vs_cql": {"seeds": len(pairs), "sooner": sum(a < b for a, b in pairs),
                              "later": sum(a > b for a, b in pairs)},
        })
    return rows


def write(root: Path, rows: list[dict]) -> None:
    atomic_write_json(root / "summary.json", rows)
    flat = ["env", "algo", "steps", "runs", "solved"]
    with open(root / "summary.csv", "w", newline="", encoding="utf-8") as f:
        w = csv.writer(f)
        w.writerow([*flat, *(f"{k}_{p}" for k in ("steps_to_solve", "solved_only",
                                                 "final_success", "auc")
                               for p in ("mean", "low", "high")), "sooner_than_cql",
                    "later_than_cql", "paired_seeds"])
        for r in rows:
            ivs = [r["steps_to_solve"], r["steps_to_solve_solved_only"], r["final_success"],
                   r["auc"]]
            w.writerow([*(r[k] for k in flat),
                        *(("" if iv is None else iv[p]) for iv in ivs
                          for p in ("mean", "low", "high")),
                        r["paired_vs_cql"]["sooner"], r["paired_vs_cql"]["later"],
                        r["paired_vs_cql"]["seeds"]])
    head = ["env", "algo", "solved", "steps to solve (censored)", "solved only",
            "final success", "AUC", "vs CQL: sooner / later"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        pv = r["paired_vs_cql"]
        vs = "-" if r["algo"] == "cql" else f"{pv['sooner']} / {pv['later']}"
        lines.append(f"| {r['env']} | {r['algo']} | {r['solved']}/{r['runs']} | "
                     f"{_fmt(r['steps_to_solve'])} | {_fmt(r['steps_to_solve_solved_only'])} | "
                     f"{_fmt(r['final_success'], 2)} | {_fmt(r['auc'], 3)} | {vs} |")
    (root / "table.md").write_text("\n".join(lines) + "\n", encoding="utf-8")


def main() -> int:
    root = Path(sys.argv[1]) if len(sys.argv) > 1 else Path("docs/results/rs_cra_longest")
    folders = {env: root / env for env in ENVS}
    for arg in sys.argv[2:]:
        name, _, path = arg.partition("=")
        if name not in folders or not path:
            print(f"error: {arg!r}: expected NAME=DIR with NAME one of {', '.join(ENVS)}",
                  file=sys.stderr)
            return 2
        folders[name] = Path(path)
    rows = [r for env in ENVS if (folders[env] / "config.json").exists()
            for r in env_rows(folders[env])]
    write(root, rows)
    print((root / "table.md").read_text(), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
