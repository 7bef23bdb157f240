"""Run the language fuzzer (tests/fuzz/fuzzer.py) for many cases and print what happened.

    python scripts/fuzz.py --cases 10000 [--seed 1] [--max-size 3000] [--limit 60]

Prints the number of cases by exit codes of (check, compile, simulate), every problem (exit
code outside {0, 1, 2}, traceback, internal error, hang past --limit seconds, check ok but
compile or simulate not), and the slowest cases.  Exit 1 when there was any problem.  CI runs
the same fuzzer with a few hundred cases (tests/fuzz/test_fuzz.py).
"""

from __future__ import annotations

import argparse
import collections
import random
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))  # the fuzzer lives with the tests, which are not installed

from tests.fuzz.fuzzer import cases, check_case  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", type=int, default=10_000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--max-size", type=int, default=3000,
                    help="longest chain / deepest nesting a mutation writes")
    ap.add_argument("--limit", type=float, default=60.0, help="per-case time limit, seconds")
    ap.add_argument("--progress", type=int, default=500, help="a line every N cases")
    args = ap.parse_args()
    by_codes: collections.Counter = collections.Counter()
    problems: list[str] = []
    slowest: list[tuple[float, str]] = []
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for i, (name, text) in enumerate(cases(args.cases, args.seed, args.max_size), 1):
            out = check_case(name, text, random.Random(name), args.limit, Path(tmp))
            by_codes[" ".join(f"{k}={v}" for k, v in out.codes.items())] += 1
            if out.problem:
                problems.append(f"{name}: {out.problem}")
            slowest = sorted([*slowest, (out.seconds, name)])[-5:]
            if args.progress and i % args.progress == 0:
                print(f"... {i} cases, {len(problems)} problem(s), "
                      f"{time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)
    print(f"{args.cases} cases (seed {args.seed}, max size {args.max_size}) in "
          f"{time.perf_counter() - t0:.0f} s")
    for codes, n in by_codes.most_common():
        print(f"  {n:>6}  {codes}")
    internal = sum("internal error" in p or "Traceback" in p for p in problems)
    print(f"problems: {len(problems)} (internal errors / tracebacks: {internal})")
    for p in problems:
        print(f"  {p}")
    print("slowest: " + "; ".join(f"{s:.1f} s {n}" for s, n in reversed(slowest)))
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
