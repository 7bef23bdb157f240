"""Summarise the PuckWorld sweep: bootstrap 95% CIs over seeds (Appendix B), figures, a table.

    .venv/bin/python scripts/experiments/puckworld_summary.py

Reads <root>/<spec>/<algo>/seed<k>/curve.json (root: docs/results/puckworld, or --root);
writes summary.json, summary.md and <spec>.png into <root>.  Curves of different lengths are cut
to the shortest common evaluation schedule of their algorithm.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "docs/results/puckworld"
ORDER = ("dqn", "crm-dqn", "cdqn", "cdqn+rs", "crm-dqn+rs", "hcra-dqn", "hrm-dqn")


def load(root: Path, spec: str) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {}
    for algo in ORDER:
        runs = sorted((root / spec / algo).glob("seed*/curve.json"))
        if runs:
            out[algo] = [json.loads(p.read_text()) for p in runs]
    return out


def main(argv: list[str] | None = None) -> int:
    import argparse

    import matplotlib

    ap = argparse.ArgumentParser(description="summarise a PuckWorld sweep")
    ap.add_argument("--root", type=Path, default=RESULTS)
    root = ap.parse_args(argv).root

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cra_lang.experiments.stats import bootstrap_band, bootstrap_ci

    summary: dict[str, dict] = {}
    lines = ["| spec | algo | seeds | steps | final return (95% CI) | final success | "
             "final progress (95% CI) | mean return over curve (95% CI) | env steps/s |",
             "|" + "---|" * 9]
    for spec in ("sparse", "dense"):
        runs = load(root, spec)
        if not runs:
            continue
        fig, (ax, axp) = plt.subplots(1, 2, figsize=(11, 4))
        for algo, rs in runs.items():
            t = min(len(r["steps"]) for r in rs)
            steps = np.asarray(rs[0]["steps"][:t])
            ret = np.array([r["returns"][:t] for r in rs])
            mean, lo, hi = bootstrap_band(ret)
            ax.plot(steps, mean, label=f"{algo} (n={len(rs)})")
            ax.fill_between(steps, lo, hi, alpha=0.2)
            prog = np.array([r["progress"][:t] for r in rs])
            pm, plo, phi = bootstrap_band(prog)
            axp.plot(steps, pm, label=algo)
            axp.fill_between(steps, plo, phi, alpha=0.2)
            fprog = bootstrap_ci(prog[:, -1])
            final = bootstrap_ci(ret[:, -1])
            auc = bootstrap_ci(ret.mean(axis=1))
            succ = float(np.mean([r["success"][t - 1] for r in rs]))
            sps = float(np.mean([r["env_steps_per_s"] for r in rs]))
            summary.setdefault(spec, {})[algo] = {
                "seeds": [r["seed"] for r in rs], "steps": int(steps[-1]),
                "final_return": final.to_dict(), "mean_return": auc.to_dict(),
                "final_progress": fprog.to_dict(),
                "final_success": succ, "env_steps_per_s": sps}
            lines.append(f"| {spec} | {algo} | {len(rs)} | {int(steps[-1])} | "
                         f"{final.mean:.2f} [{final.low:.2f}, {final.high:.2f}] | {succ:.2f} | "
                         f"{fprog.mean:.1f} [{fprog.low:.1f}, {fprog.high:.1f}] | "
                         f"{auc.mean:.2f} [{auc.low:.2f}, {auc.high:.2f}] | {sps:.0f} |")
        ax.set_xlabel("env steps")
        ax.set_ylabel("greedy return (mean, 95% bootstrap CI)")
        ax.set_title(f"PuckWorld {spec} (t1t2t3_{spec}.cra)")
        ax.legend(fontsize=7)
        axp.set_xlabel("env steps")
        axp.set_ylabel("greedy progress (configuration advances, max 33)")
        axp.set_title("progress (mean, 95% bootstrap CI)")
        fig.tight_layout()
        fig.savefig(root / f"{spec}.png", dpi=110)
        plt.close(fig)
    (root / "summary.json").write_text(json.dumps(summary, indent=1))
    (root / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
