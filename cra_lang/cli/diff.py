"""`cra diff A.cra B.cra --horizon H`: are two specs the same reward function up to H steps?

Exit 0 when every label trace of length ≤ H gives the same rewards and terminations, 1 when not
(a shortest differing trace is printed, in `cra simulate --trace` tokens), 2 on bad input or
when the search passes `--max-pairs` before the horizon (inconclusive: it says how far it got).
"""

from __future__ import annotations

import argparse
import json
import sys

HELP = "compare two specs on every label trace up to a horizon"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("a", metavar="A.cra")
    p.add_argument("b", metavar="B.cra")
    p.add_argument("--horizon", type=int, default=None,
                   help="trace length H (default: the smaller declared horizon)")
    p.add_argument("--max-pairs", type=int, default=None,
                   help="stop (exit 2) past this many configuration pairs (default 2,000,000)")
    p.add_argument("--json", action="store_true")


def _reimport_hints(path_a: str, a, path_b: str, b) -> list[str]:
    """How to re-import a spec that lacks some of the other's propositions.

    `cra import-rm` declares only the propositions its file uses, so a spec it made often reads
    fewer than a hand-written one; `--propositions` (and `--exclusive`) gives it the full set.
    """
    hints = []
    for path, mine, other in ((path_a, a, b), (path_b, b, a)):
        missing = [p for p in other.propositions if p not in mine.propositions]
        if not missing:
            continue
        union = [*other.propositions, *(p for p in mine.propositions
                                        if p not in other.propositions)]
        flags = " --exclusive" if other.alphabet.exclusive else ""
        hints.append(f"{path} lacks {', '.join(missing)}; if it was made by `cra import-rm`, "
                     f"import it again with `cra import-rm --propositions {','.join(union)}"
                     f"{flags} ...`")
    return hints


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from cra_lang.analysis.equivalence import (
        DEFAULT_MAX_PAIRS,
        PAIR_LIMIT,
        AlphabetMismatch,
        SearchLimit,
        compare,
    )
    from cra_lang.api import load_machine
    from cra_lang.cli.progress import ProgressLine

    a, b = load_machine(Path(args.a)), load_machine(Path(args.b))
    horizon = args.horizon
    if horizon is None:
        declared = [h for h in (a.horizon, b.horizon) if h is not None]
        if not declared:
            print("error: neither spec declares a `horizon`; pass --horizon H", file=sys.stderr)
            return 2
        horizon = min(declared)
    if horizon <= 0:
        print("error: the horizon must be a positive number of steps", file=sys.stderr)
        return 2
    max_pairs = DEFAULT_MAX_PAIRS if args.max_pairs is None else args.max_pairs
    if not 0 < max_pairs <= PAIR_LIMIT:
        print(f"error: --max-pairs must be in [1, {PAIR_LIMIT}] (got {max_pairs})",
              file=sys.stderr)
        return 2
    try:
        with ProgressLine("cra diff") as line:
            def progress(step: int, pairs: int) -> None:
                if step % 256 == 0:
                    line.say(f"step {step:,} of {horizon:,}, {pairs:,} configuration pairs")
            result = compare(a, b, horizon, max_pairs, progress)
    except SearchLimit as err:
        print(f"error: {err}; raise --max-pairs or lower --horizon", file=sys.stderr)
        return 2
    except AlphabetMismatch as err:
        print(f"error: {err}", file=sys.stderr)
        for hint in _reimport_hints(args.a, a, args.b, b):
            print(f"hint: {hint}", file=sys.stderr)
        return 2
    d = result.difference
    if args.json:
        print(json.dumps({
            "equivalent": d is None, "horizon": horizon, "notes": list(result.notes),
            "labels_compared": result.labels_compared, "pairs_explored": result.pairs_explored,
            "difference": None if d is None else {
                "trace": " ".join(d.trace), "step": d.step, "reward": list(d.reward),
                "terminal": list(d.terminal), "state": list(d.state)},
        }, indent=2))
    else:
        for note in result.notes:
            print(f"note: {note}", file=sys.stderr)
        if d is None:
            print(f"{args.a} and {args.b}: same rewards and terminations on every trace of "
                  f"length ≤ {horizon} ({result.pairs_explored:,} configuration pairs)")
        else:
            print(f"{args.a} and {args.b} {d.describe()}")
            print(f"  cra simulate {args.a} --trace '{' '.join(d.trace)}'")
    return 0 if d is None else 1
