"""Study 4's figure and table: steps-to-solve against N, one line per algorithm.

Reads every DIR/N<k> `cra train` directory (A^N B C^N with N fixed to k), recomputes
steps-to-solve per run from the raw curves (unsolved runs count as the full budget, as in
docs/results.md) with a percentile-bootstrap 95% CI over seeds, and writes
DIR/steps_to_solve.png, DIR/table.md and DIR/summary.json.
Usage: .venv/bin/python scripts/experiments/letterworld_n_plot.py DIR
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path

from cra_lang.experiments.plots import PlotError, load_curves
from cra_lang.experiments.results import atomic_write_json
from cra_lang.experiments.stats import bootstrap_ci


def collect(root: Path) -> dict[str, dict[int, dict]]:
    """{algo: {N: {"runs", "solved", "censored": CI, "final_success": CI}}} of DIR/N<k>."""
    out: dict[str, dict[int, dict]] = {}
    for d in sorted(root.glob("N*")):
        m = re.fullmatch(r"N(\d+)", d.name)
        if not (m and (d / "config.json").is_file()):
            continue
        try:
            config, curves = load_curves(d)
        except PlotError:  # started, nothing finished yet
            continue
        for algo, runs in curves.items():
            sts = [c["steps_to_solve"] for c in runs]
            out.setdefault(algo, {})[int(m.group(1))] = {
                "runs": len(runs), "solved": sum(s is not None for s in sts),
                "steps": config["steps"],
                "censored": bootstrap_ci([config["steps"] if s is None else s
                                          for s in sts]).to_dict(),
                "final_success": bootstrap_ci([c["final_success"] for c in runs]).to_dict()}
    return out


def table(data: dict[str, dict[int, dict]]) -> str:
    ns = sorted({n for per in data.values() for n in per})
    lines = ["| algo | " + " | ".join(f"N = {n}" for n in ns) + " |",
             "|---|" + "---|" * len(ns)]
    for algo, per in data.items():
        cells = []
        for n in ns:
            r = per.get(n)
            if r is None:
                cells.append("-")
                continue
            ci = r["censored"]
            cells.append(f"{ci['mean']:.0f} [{ci['low']:.0f}, {ci['high']:.0f}] "
                         f"({r['solved']}/{r['runs']})")
        lines.append(f"| {algo} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def figure(data: dict[str, dict[int, dict]], dest: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for algo, per in data.items():
        ns = sorted(per)
        mean = [per[n]["censored"]["mean"] for n in ns]
        lo = [per[n]["censored"]["low"] for n in ns]
        hi = [per[n]["censored"]["high"] for n in ns]
        ax.plot(ns, mean, marker="o", label=algo)
        ax.fill_between(ns, lo, hi, alpha=0.2)
    budget = max(r["steps"] for per in data.values() for r in per.values())
    ax.axhline(budget, color="grey", lw=0.8, ls="--", label="budget (unsolved)")
    ax.set_xlabel("N (fixed per run)")
    ax.set_ylabel("steps to solve (unsolved = budget)")
    ax.set_yscale("log")
    ax.set_xticks(sorted({n for per in data.values() for n in per}))
    ax.set_title("A^N B C^N in LetterWorld-v0: steps to solve against N")
    ax.legend(fontsize=8)
    ax.text(0.01, 0.01, "mean over seeds; bands: 95% bootstrap CI of the mean",
            transform=ax.transAxes, fontsize=7)
    fig.tight_layout()
    fig.savefig(dest)
    plt.close(fig)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("dir", type=Path)
    args = ap.parse_args()
    data = collect(args.dir)
    if not data:
        raise SystemExit(f"{args.dir}: no N<k> result directories")
    atomic_write_json(args.dir / "summary.json",
                      {a: {str(n): r for n, r in per.items()} for a, per in data.items()})
    (args.dir / "table.md").write_text(table(data))
    figure(data, args.dir / "steps_to_solve.png")
    print(table(data), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
