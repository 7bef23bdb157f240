"""`cra simulate FILE --trace 'A B - C'`: step a compiled spec through a label trace.

A trace token is '-' (no proposition holds) or declared propositions joined by '+'.  A token
that names no label of the machine is a usage error (exit 2), reported in one line.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cra_lang.cli.params import add_param_argument, overrides

HELP = "step a spec through a label trace"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE")
    add_param_argument(p)
    p.add_argument("--trace", required=True,
                   help="space-separated labels: '-' for none, props joined by '+'")
    p.add_argument("--json", action="store_true")


def _steps(m, labels: list[int]) -> list[dict]:
    """Run the trace; stops at a terminal state (a note says how many tokens were left)."""
    from cra_lang.machine.trace import run_trace

    steps, left = run_trace(m, labels)
    if left:
        print(f"note: a terminal state was reached at step {len(steps)}; "
              f"{left} remaining token(s) ignored", file=sys.stderr)
    return [{"label": m.alphabet.format(s.label), "state": m.states[s.state],
             "counters": dict(zip(m.counters, s.counters, strict=True)), "reward": s.reward,
             "terminal": s.terminal} for s in steps]


def _print_table(m, steps: list[dict]) -> None:
    start = m.initial()
    cs = ", ".join(f"{k}={v}" for k, v in zip(m.counters, start[1], strict=True))
    print(f"{'step':>4}  {'label':<10} {'state':<12} {'counters':<20} {'reward':>8}  terminal")
    print(f"{0:>4}  {'':<10} {m.states[start[0]]:<12} {cs:<20} {'':>8}")
    total = 0.0
    for i, s in enumerate(steps, 1):
        cs = ", ".join(f"{k}={v}" for k, v in s["counters"].items())
        term = {"accept": "accept", "reject": "reject"}.get(m.kinds[m.state_index(s["state"])],
                                                            "")
        print(f"{i:>4}  {s['label']:<10} {s['state']:<12} {cs:<20} {s['reward']:>8g}  {term}")
        total += s["reward"]
    if m.continuing:  # no success state: a continuing task succeeds by its return
        bar = f">= {m.success_return:g}" if m.success_return is not None else "> 0"
        verdict = "success" if m.succeeded(None, total) else "no success yet"
        print(f"return {total:g} (continuing task: {verdict}; success when the return {bar})")
    else:
        print(f"return {total:g}")


def run(args: argparse.Namespace) -> int:
    from cra_lang.api import load_machine
    from cra_lang.machine.trace import FeatureRewardError, TraceError, parse_trace

    m = load_machine(Path(args.file), params=overrides(args))
    try:
        labels = parse_trace(m.alphabet, args.trace)
    except TraceError as err:
        print(f"error: --trace: {err}", file=sys.stderr)
        return 2
    try:
        steps = _steps(m, labels)
    except FeatureRewardError as err:
        print(f"error: {err}; `cra simulate` steps constant rewards only", file=sys.stderr)
        return 1
    if args.json:
        print(json.dumps(steps, indent=2))
        return 0
    _print_table(m, steps)
    return 0
