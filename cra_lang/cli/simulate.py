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


class TraceError(ValueError):
    """A --trace token that is not a label of the machine."""


def parse_trace(alphabet, trace: str) -> list[int]:
    """Label indices of a trace; TraceError names the first bad token and why."""
    labels = []
    for pos, tok in enumerate(trace.split(), 1):
        parts = tok.split("+")
        seen: set[str] = set()
        for part in parts if tok != "-" else ():
            if part and part in seen:
                raise TraceError(f"trace token {pos} {tok!r}: proposition {part!r} is named "
                                 f"twice")
            seen.add(part)
        try:
            labels.append(alphabet.parse_token(tok))
        except ValueError as err:
            raise TraceError(f"trace token {pos} {tok!r}: {err}") from None
    return labels


class FeatureRewardError(ValueError):
    """A step fired a reward term over features, which a label trace cannot give."""


def _steps(m, labels: list[int]) -> list[dict]:
    """Run the trace; stops at a terminal state (a note says how many tokens were left)."""
    u, c = m.initial()
    steps = []
    for i, lab in enumerate(labels):
        try:
            nu, nc, r = m.step(u, c, lab)
        except ValueError as err:  # Reward.__call__ without features
            raise FeatureRewardError(f"step {i + 1}: {err}") from None
        steps.append({"label": m.alphabet.format(lab), "state": m.states[nu],
                      "counters": dict(zip(m.counters, nc, strict=True)), "reward": r,
                      "terminal": bool(m.terminal[nu])})
        u, c = nu, nc
        if m.terminal[u]:
            if i + 1 < len(labels):
                print(f"note: a terminal state was reached at step {i + 1}; "
                      f"{len(labels) - i - 1} remaining token(s) ignored", file=sys.stderr)
            break
    return steps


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
