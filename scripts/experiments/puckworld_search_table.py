"""One line per search point: greedy success (and return) per evaluation, mean over seeds.

Usage: python scripts/experiments/puckworld_search_table.py DIR...  (each a `cra train` output
folder with one deep algorithm).  Prints the final greedy success with its bootstrap CI from
summary.json, then the mean success at every evaluation, so a reader sees whether it still rises.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def describe(folder: Path) -> str:
    """The point's final success (95% CI over seeds) and its mean success curve."""
    summary = json.loads((folder / "summary.json").read_text())
    lines = []
    for algo, s in summary.items():
        f = s["final_success"]
        curves = [json.loads(p.read_text()) for p in sorted((folder / algo).glob("seed_*.json"))]
        steps = curves[0]["steps"][:min(len(c["steps"]) for c in curves)]
        mean = [sum(c["success"][i] for c in curves) / len(curves) for i in range(len(steps))]
        ret = [sum(c["eval_return"][i] for c in curves) / len(curves) for i in range(len(steps))]
        finals = " ".join(f"{c['success'][-1]:.1f}" for c in curves)
        lines.append(f"{folder.name} {algo}: final success {f['mean']:.2f} "
                     f"[{f['low']:.2f}, {f['high']:.2f}] (seeds: {finals}), "
                     f"{s['steps_per_second']:.0f} steps/s/seed")
        pairs = zip(steps, mean, strict=True)
        lines.append("  success " + " ".join(f"{k // 1000}k:{m:.2f}" for k, m in pairs))
        lines.append("  return  " + " ".join(f"{r:.0f}" for r in ret))
    return "\n".join(lines)


if __name__ == "__main__":
    print("\n".join(describe(Path(a)) for a in sys.argv[1:]))
