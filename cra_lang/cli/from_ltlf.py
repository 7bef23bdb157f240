"""`cra from-ltlf "F (coffee & F office)" [-o OUT.cra]`: an LTLf formula -> a checked `.cra` spec.

Argument parsing and printing only; the construction is `cra_lang.lang.ltlf` and the text comes
from the one printer, `cra_lang.lang.printer`.  The written spec is parsed and checked again
before it is written.  Exit codes: 0 written, 1 the formula is refused (a located diagnostic
inside the formula), 2 usage or I/O.
"""

from __future__ import annotations

import argparse
import re
import sys

HELP = "turn an LTLf formula such as 'F (coffee & F office)' into a .cra spec"


def _names(value: str) -> list[str]:
    return [p for p in re.split(r"[,\s]+", value) if p]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("formula", metavar="FORMULA",
                   help="LTLf over propositions: ! & | -> <-> true false, X (strong next), "
                   "WX (weak next), F, G, U, R; finite non-empty traces")
    p.add_argument("-o", "--output", help="output .cra file (default: standard output)")
    reading = p.add_mutually_exclusive_group()
    reading.add_argument("--goal", dest="reading", action="store_const", const="goal",
                         help="complete at the first step that satisfies the formula "
                         "(the default)")
    reading.add_argument("--constraint", dest="reading", action="store_const",
                         const="constraint",
                         help="never complete; fail at the first step after which the formula "
                         "cannot be satisfied (written as a continuing spec)")
    p.set_defaults(reading="goal")
    p.add_argument("--propositions", type=_names, default=None,
                   help="the alphabet, e.g. a,b,c,n (default: the formula's)")
    p.add_argument("--exclusive", action="store_true",
                   help="at most one proposition holds per step (LetterWorld, OfficeWorld)")
    p.add_argument("--name", default=None,
                   help="machine name (default: from the output file name, else 'formula')")
    p.add_argument("--horizon", type=int, default=None, metavar="H",
                   help="episode length to declare")
    p.add_argument("--reward", type=float, default=None,
                   help="reward paid on completion (goal, default 1) or on failure "
                   "(constraint, default none)")


def _usage_error(args: argparse.Namespace) -> str | None:
    """The one-line problem with a flag, if any."""
    import math
    from pathlib import Path

    from cra_lang.lang.rm_front import CRA_KEYWORDS, horizon_problem, name_problem

    if args.name is None:
        stem = re.sub(r"[^A-Za-z0-9_]", "_", Path(args.output).stem) if args.output else ""
        ok = re.match(r"[A-Za-z_]", stem) and stem not in CRA_KEYWORDS
        args.name = stem if ok else "formula"
    if problem := name_problem(args.name):
        return f"--name {args.name!r}: {problem}"
    if args.horizon is not None and (problem := horizon_problem(args.horizon)):
        return f"--horizon {args.horizon}: {problem}"
    if args.reward is not None and not math.isfinite(args.reward):
        return f"--reward {args.reward}: not a finite number"
    bad = [n for n in args.propositions or [] if name_problem(n)]
    if bad:
        return f"{bad[0]!r} is not a proposition name: {name_problem(bad[0])}"
    return None


def run(args: argparse.Namespace) -> int:
    from cra_lang.api import load
    from cra_lang.cli.output import write_spec
    from cra_lang.lang.ltlf import header, ltlf_spec
    from cra_lang.lang.printer import Layout, format_spec

    problem = _usage_error(args)
    if problem:
        print(f"cra from-ltlf: error: {problem}", file=sys.stderr)
        return 2
    spec, m = ltlf_spec(args.formula, propositions_=args.propositions,
                        exclusive=args.exclusive, reading=args.reading, name=args.name,
                        horizon=args.horizon, reward=args.reward)
    text = format_spec(spec, header(args.formula, args.reading), layout=Layout(grouped=True))
    load(text, file=args.output or "<output>")  # the printed spec must check, or nothing is written
    print(f"{args.formula}: {args.reading}, {len(m.states)} states, {len(m.transitions)} "
          f"transitions (minimal DFA of the formula: {m.dfa_states} states, built in "
          f"{m.seconds * 1e3:.1f} ms)", file=sys.stderr)
    return write_spec(text, args.output)
