"""Interleaved before/after timing of `cra check FILE` in two source trees.

    python scripts/check_before_after.py --before /tmp/main-2b9b5f2 --runs 3 FILE...

Each run starts `python -m cra_lang.cli check FILE` once per tree (PYTHONPATH = the tree,
bytecode compiled first and cached as usual, whatever PYTHONDONTWRITEBYTECODE says),
alternating, and prints per file and tree the median CPU seconds (user + system of the child:
what a loaded shared host distorts least) and wall seconds, with the load average before and
after.  "before" is a checkout of the old commit (e.g.
`git archive 2b9b5f2 | tar -x -C /tmp/main-2b9b5f2`); "after" is this tree.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _env(tree: str) -> dict[str, str]:
    """The children's environment: `tree` first on the path, bytecode written and read as
    after `pip install` (a PYTHONDONTWRITEBYTECODE=1 shell would time the compiler too)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    return {**env, "PYTHONPATH": tree}


def once(tree: str, path: str) -> tuple[float, float]:
    """(CPU, wall) seconds of one `cra check` process run from `tree`."""
    env = _env(tree)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "cra_lang.cli", "check", path], cwd=tree, env=env,
                   capture_output=True, check=False)
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime), wall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--before", required=True, help="source tree of the old commit")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("files", nargs="+")
    args = ap.parse_args()
    trees = {"before": str(Path(args.before).resolve()), "after": str(ROOT)}
    files = [str(Path(f).resolve()) for f in args.files]
    times: dict[tuple[str, str], list[tuple[float, float]]] = {
        (k, f): [] for k in trees for f in files}
    for tree in trees.values():  # untimed: writes the bytecode of both trees
        subprocess.run([sys.executable, "-m", "compileall", "-q", f"{tree}/cra_lang"],
                       env=_env(tree), capture_output=True, check=False)
    print(f"load average {os.getloadavg()[0]:.1f}")
    for _ in range(args.runs):
        for f in files:
            for k, tree in trees.items():
                times[(k, f)].append(once(tree, f))
    for f in files:
        for k in trees:
            cpu = statistics.median(t[0] for t in times[(k, f)])
            wall = statistics.median(t[1] for t in times[(k, f)])
            print(f"{Path(f).name:<24} {k:<6} CPU {cpu:.2f} s  wall {wall:.2f} s")
    print(f"load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
