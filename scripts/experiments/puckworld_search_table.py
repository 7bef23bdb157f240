"""One line per search point (or study algorithm): greedy success, return and progress.

Usage: python scripts/experiments/puckworld_search_table.py [--markdown] DIR...  (each a
`cra train` output folder).  Plain: the final greedy success with its bootstrap CI from
summary.json and the mean success and return at every evaluation, so a reader sees whether it
still rises.  --markdown: one table row per (folder, algorithm) with 95% percentile-bootstrap
CIs over seeds (cra_lang.experiments.stats) of the final success, the best evaluation's success
(the evaluation whose mean over seeds is highest), each seed's mean success over the last 60% of
the run (the evaluations from 40% of the budget on: a plateau's level, less noisy than one
evaluation of 10 episodes), the final return and the final progress (greedy steps that advanced
the configuration without failing; 33 = the whole task).
--paired DIR A B: algorithm A against B on the same seeds of one folder: each seed's late mean
success (as above) of A minus B, with its bootstrap CI and how many seeds are higher.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from cra_lang.experiments.results import algo_curves
from cra_lang.experiments.stats import bootstrap_ci


def load(folder: Path) -> dict[str, list[dict]]:
    """{algo: [curve per seed]} of the finished runs in a `cra train` folder (none: left out)."""
    algos = json.loads((folder / "config.json").read_text())["algos"]
    runs = {a: algo_curves(folder, a) for a in algos}
    return {a: done for a, c in runs.items() if (done := [r for r in c if r.get("complete")])}


def matrix(curves: list[dict], key: str) -> tuple[list[int], np.ndarray]:
    """(evaluation steps, [seeds, evaluations] array of `key`), cut to the shortest curve."""
    n = min(len(c["steps"]) for c in curves)
    return curves[0]["steps"][:n], np.array([c[key][:n] for c in curves], dtype=np.float64)


def ci(values: np.ndarray, digits: int = 2) -> str:
    i = bootstrap_ci(values)
    return f"{i.mean:.{digits}f} [{i.low:.{digits}f}, {i.high:.{digits}f}]"


def describe(folder: Path) -> str:
    """The point's final success (95% CI over seeds) and its mean success and return curves."""
    lines = []
    for algo, curves in load(folder).items():
        steps, succ = matrix(curves, "success")
        _, ret = matrix(curves, "eval_return")
        finals = " ".join(f"{v:.1f}" for v in succ[:, -1])
        lines.append(f"{folder.name} {algo}: final success {ci(succ[:, -1])} (seeds: {finals})")
        means = zip(steps, succ.mean(0), strict=True)
        lines.append("  success " + " ".join(f"{k // 1000}k:{m:.2f}" for k, m in means))
        lines.append("  return  " + " ".join(f"{r:.0f}" for r in ret.mean(0)))
    return "\n".join(lines)


def markdown(folder: Path) -> list[str]:
    """One table row per algorithm of the folder."""
    rows = []
    for algo, curves in load(folder).items():
        steps, succ = matrix(curves, "success")
        _, ret = matrix(curves, "eval_return")
        _, prog = matrix(curves, "progress")
        best = int(np.argmax(succ.mean(0)))
        late = succ[:, np.asarray(steps) >= 0.4 * steps[-1]].mean(1)
        sps = np.mean([c["steps_per_second"] for c in curves])
        rows.append(f"| {folder.name} | {algo} | {len(curves)} | {steps[-1]:,} | "
                    f"{ci(succ[:, -1])} | {ci(succ[:, best])} at {steps[best] // 1000}k | "
                    f"{ci(late)} | {ci(ret[:, -1], 1)} | {ci(prog[:, -1], 1)} | {sps:.0f} |")
    return rows


def late_means(curves: list[dict]) -> dict[int, float]:
    """{seed: mean greedy success over the last 60% of the run}."""
    steps, succ = matrix(curves, "success")
    late = succ[:, np.asarray(steps) >= 0.4 * steps[-1]].mean(1)
    return {c["seed"]: float(v) for c, v in zip(curves, late, strict=True)}


def paired(folder: Path, a: str, b: str) -> str:
    """A minus B in late mean success over the seeds both finished."""
    runs = load(folder)
    missing = [x for x in (a, b) if x not in runs]
    if missing:
        raise SystemExit(f"error: {folder} has no finished runs of {', '.join(missing)}")
    la, lb = late_means(runs[a]), late_means(runs[b])
    seeds = sorted(set(la) & set(lb))
    diff = np.array([la[s] - lb[s] for s in seeds])
    higher = int((diff > 0).sum())
    return (f"{folder.name}: {a} - {b}, late mean success, {len(seeds)} paired seeds: "
            f"{ci(diff, 3)}; {a} higher on {higher}, lower on {int((diff < 0).sum())}")


HEADER = ("| point | algo | seeds | steps | final success | best evaluation | late mean success | "
          "final return | final progress | steps/s per seed |\n"
          "|---|---|---|---|---|---|---|---|---|---|")

if __name__ == "__main__":
    args = sys.argv[1:]
    if args and args[0] == "--paired":
        if len(args) != 4:
            raise SystemExit("usage: puckworld_search_table.py --paired DIR A B")
        print(paired(Path(args[1]), args[2], args[3]))
    elif args and args[0] == "--markdown":
        print("\n".join([HEADER, *(r for a in args[1:] for r in markdown(Path(a)))]))
    else:
        print("\n".join(describe(Path(a)) for a in args))
