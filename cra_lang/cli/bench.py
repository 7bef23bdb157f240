"""`cra bench`: performance benchmarks against other implementations.

`cra bench machine` times our compiled machine against pyrewardmachines 1.1.1 on LetterWorld
A^N B C^N (see cra_lang.bench.machine).  Only argparse is imported here; the benchmark, numpy and
pycrm load inside `run`, so building the CLI stays fast.
"""

from __future__ import annotations

import argparse
import json
import sys

HELP = "benchmark machine stepping against pyrewardmachines"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    sub = parser.add_subparsers(dest="bench", metavar="BENCHMARK")
    sub.required = True
    m = sub.add_parser("machine", help="scalar and counterfactual stepping vs pycrm 1.1.1")
    m.add_argument("--repeats", type=int, default=7,
                   help="interleaved rounds; figures are their median (default 7)")
    m.add_argument("--json", action="store_true", help="print the full JSON result")
    m.add_argument("--min-time", type=float, default=0.2, metavar="S",
                   help="least seconds per measurement (default 0.2)")
    m.add_argument("--steps", type=int, default=10_000,
                   help="recorded transitions in the scalar workload (default 10000)")
    m.add_argument("--configs", type=int, default=10_000,
                   help="configurations in the large counterfactual set (default 10000)")
    m.add_argument("--label", default="C",
                   help="label of the counterfactual step: '-', A, B or C (default C)")
    m.add_argument("--seed", type=int, default=0)
    m.add_argument("--profile", action="store_true",
                   help="instead, print a cProfile of our scalar step on the workload")


def run(args: argparse.Namespace) -> int:
    if args.repeats < 1 or args.steps < 1 or args.configs < 2 or not args.min_time > 0:
        print("error: --repeats and --steps must be >= 1, --configs >= 2, --min-time > 0",
              file=sys.stderr)
        return 2
    from cra_lang.bench.machine import BenchError, format_report, profile_scalar, run_benchmark

    try:
        if args.profile:
            print(profile_scalar(steps=args.steps, seed=args.seed))
            return 0
        res = run_benchmark(repeats=args.repeats, min_time=args.min_time, steps=args.steps,
                            configs=args.configs, label=args.label, seed=args.seed)
    except BenchError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(json.dumps(res, indent=2) if args.json else format_report(res))
    return 0
