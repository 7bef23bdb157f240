"""Summarise the PuckWorld sweep: bootstrap 95% CIs over seeds (Appendix B), figures, a table.

    .venv/bin/python scripts/experiments/puckworld_summary.py

Reads docs/results/puckworld/<spec>/<algo>/seed<k>/curve.json; writes summary.json,
summary.md and <spec>.png into docs/results/puckworld/.  Curves of different lengths are cut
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


def load(spec: str) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {}
    for algo in ORDER:
        runs = sorted((RESULTS / spec / algo).glob("seed*/curve.json"))
        if runs:
            out[algo] = [json.loads(p.read_text()) for p in runs]
    return out


def main() -> int:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cra_lang.stats import bootstrap_band, bootstrap_ci

    summary: dict[str, dict] = {}
    lines = ["| spec | algo | seeds | steps | final return (95% CI) | final success | "
             "mean return over curve (95% CI) | env steps/s |", "|" + "---|" * 8]
    for spec in ("sparse", "dense"):
        runs = load(spec)
        if not runs:
            continue
        fig, ax = plt.subplots(figsize=(6, 4))
        for algo, rs in runs.items():
            t = min(len(r["steps"]) for r in rs)
            steps = np.asarray(rs[0]["steps"][:t])
            ret = np.array([r["returns"][:t] for r in rs])
            mean, lo, hi = bootstrap_band(ret)
            ax.plot(steps, mean, label=f"{algo} (n={len(rs)})")
            ax.fill_between(steps, lo, hi, alpha=0.2)
            final = bootstrap_ci(ret[:, -1])
            auc = bootstrap_ci(ret.mean(axis=1))
            succ = float(np.mean([r["success"][t - 1] for r in rs]))
            sps = float(np.mean([r["env_steps_per_s"] for r in rs]))
            summary.setdefault(spec, {})[algo] = {
                "seeds": [r["seed"] for r in rs], "steps": int(steps[-1]),
                "final_return": final.to_dict(), "mean_return": auc.to_dict(),
                "final_success": succ, "env_steps_per_s": sps}
            lines.append(f"| {spec} | {algo} | {len(rs)} | {int(steps[-1])} | "
                         f"{final.mean:.2f} [{final.low:.2f}, {final.high:.2f}] | {succ:.2f} | "
                         f"{auc.mean:.2f} [{auc.low:.2f}, {auc.high:.2f}] | {sps:.0f} |")
        ax.set_xlabel("env steps")
        ax.set_ylabel("greedy return (mean, 95% bootstrap CI)")
        ax.set_title(f"PuckWorld {spec} (t1t2t3_{spec}.cra)")
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(RESULTS / f"{spec}.png", dpi=110)
        plt.close(fig)
    (RESULTS / "summary.json").write_text(json.dumps(summary, indent=1))
    (RESULTS / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
