"""`cra from-pattern "A^n B C^n" [-o OUT.cra]`: a counting pattern -> a checked `.cra` spec.

Argument parsing and printing only; the construction is `cra_lang.lang.pattern` and the text
comes from the one printer, `cra_lang.lang.printer`.  The written spec is parsed and checked
again before it is written.  Exit codes: 0 written, 1 the pattern is refused (a located
diagnostic inside the pattern), 2 usage or I/O.
"""

from __future__ import annotations

import argparse
import re
import sys

HELP = "turn a counting pattern such as 'A^n B C^n' into a .cra spec"


def _names(value: str) -> list[str]:
    return [p for p in re.split(r"[,\s]+", value) if p]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("pattern", metavar="PATTERN",
                   help="blocks of regular expressions over propositions, each optionally "
                   "raised to ^var (shared variables: equal counts) or {count}")
    p.add_argument("-o", "--output", help="output .cra file (default: standard output)")
    p.add_argument("--propositions", type=_names, default=None,
                   help="the alphabet, e.g. A,B,C (default: the pattern's, then --ignore)")
    p.add_argument("--exclusive", action="store_true",
                   help="at most one proposition holds per step (LetterWorld, OfficeWorld)")
    p.add_argument("--ignore", type=_names, default=[],
                   help="propositions whose steps are skipped, e.g. D,E")
    p.add_argument("--name", default=None,
                   help="machine name (default: from the output file name, else 'language')")
    p.add_argument("--horizon", type=int, default=None, metavar="H",
                   help="episode length to declare")
    p.add_argument("--reward", type=float, default=1.0,
                   help="reward paid on completion (default: 1)")


def _usage_error(args: argparse.Namespace) -> str | None:
    """The one-line problem with a flag, if any."""
    import math
    from pathlib import Path

    from cra_lang.lang.rm_front import CRA_KEYWORDS, horizon_problem, name_problem

    if args.name is None:
        stem = re.sub(r"[^A-Za-z0-9_]", "_", Path(args.output).stem) if args.output else ""
        ok = re.match(r"[A-Za-z_]", stem) and stem not in CRA_KEYWORDS
        args.name = stem if ok else "language"
    if problem := name_problem(args.name):
        return f"--name {args.name!r}: {problem}"
    if args.horizon is not None and (problem := horizon_problem(args.horizon)):
        return f"--horizon {args.horizon}: {problem}"
    if not math.isfinite(args.reward):
        return f"--reward {args.reward}: not a finite number"
    bad = [n for n in [*(args.propositions or []), *args.ignore] if name_problem(n)]
    if bad:
        return f"{bad[0]!r} is not a proposition name: {name_problem(bad[0])}"
    if args.propositions is not None:
        missing = [n for n in args.ignore if n not in args.propositions]
        if missing:
            return f"--ignore {missing[0]}: not among --propositions"
    return None


def run(args: argparse.Namespace) -> int:
    from cra_lang.api import load
    from cra_lang.cli.output import write_spec
    from cra_lang.lang.pattern import header, pattern_spec
    from cra_lang.lang.printer import Layout, format_spec

    problem = _usage_error(args)
    if problem:
        print(f"cra from-pattern: error: {problem}", file=sys.stderr)
        return 2
    spec, exp = pattern_spec(args.pattern, propositions=args.propositions,
                             exclusive=args.exclusive, ignore=args.ignore, name=args.name,
                             horizon=args.horizon, reward=args.reward)
    text = format_spec(spec, header(args.pattern, args.ignore), layout=Layout(grouped=True))
    load(text, file=args.output or "<output>")  # the printed spec must check, or nothing is written
    size = exp.size
    print(f"{args.pattern}: {size['states']} states, {size['counters']} counters, "
          f"{size['transitions']} transitions", file=sys.stderr)
    return write_spec(text, args.output)
