"""`cra import-rm FILE.txt [-o OUT.cra]`: a reward_machines RM text file -> a `.cra` spec.

Argument parsing and printing only; the translation is `cra_lang.lang.rm_front`.  Exit codes:
0 written, 1 the RM file has errors or cannot be imported (nothing is written), 2 usage or I/O.
A spec is written only if `cra check` accepts it.  An RM of a continuing task (no terminal, or
none entered with a positive reward, or none reachable) becomes a `continuing` spec, with one
note on stderr saying why.
"""

from __future__ import annotations

import argparse
import re
import sys

HELP = "convert a reward machine in the reward_machines text format to a .cra spec"


def _split_props(value: str) -> list[str]:
    """'abcdefgn' (one-character propositions) or 'a,b,c' (names)."""
    if "," in value or " " in value:
        return [p for p in re.split(r"[,\s]+", value) if p]
    return list(value)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("file", help="reward_machines RM text file (e.g. t1.txt)")
    parser.add_argument("-o", "--output", help="output .cra file (default: standard output)")
    parser.add_argument("--published-fall-off-reward", action="store_true",
                        help="reproduce the published reward_machines code: a fall-off pays the "
                        "reward of the state's transition into a terminal (default: 0)")
    parser.add_argument("--propositions", type=_split_props, default=None,
                        help="the alphabet, e.g. abcdefgn or a,b,c (default: those used)")
    parser.add_argument("--exclusive", action="store_true",
                        help="at most one proposition holds per step (OfficeWorld)")
    parser.add_argument("--name", default=None,
                        help="machine name, a .cra identifier (default: from the file name)")
    parser.add_argument("--horizon", default=None, metavar="H",
                        help="episode length to declare, a positive integer")


def _usage_error(args: argparse.Namespace) -> str | None:
    """The one-line problem with --name or --horizon, if any (also parses --horizon)."""
    from cra_lang.lang.rm_front import horizon_problem, name_problem

    if args.name is not None and (problem := name_problem(args.name)):
        return f"--name {args.name!r}: {problem}"
    if args.horizon is not None:
        text = str(args.horizon)
        if not re.fullmatch(r"[+-]?[0-9]+", text.strip()):
            return f"--horizon {text!r}: not an integer"
        args.horizon = int(text)
        if problem := horizon_problem(args.horizon):
            return f"--horizon {text}: {problem}"
    return None


def run(args: argparse.Namespace) -> int:
    from cra_lang.cli.output import write_spec
    from cra_lang.lang.diagnostics import CraError
    from cra_lang.lang.fmt import format_text
    from cra_lang.lang.rm_front import import_rm, read_rm_file

    problem = _usage_error(args)
    if problem:
        print(f"cra import-rm: error: {problem}", file=sys.stderr)
        return 2
    notices: list[str] = []
    try:
        text = read_rm_file(args.file)
        spec = import_rm(text, args.file, published_fall_off_reward=args.published_fall_off_reward,
                         propositions=args.propositions, exclusive=args.exclusive,
                         name=args.name, horizon=args.horizon, notices=notices)
        spec = format_text(spec, args.output or "<stdout>")  # in `cra fmt`'s layout, as specs/
    except OSError as err:
        print(f"{args.file}: error: {err.strerror or err}", file=sys.stderr)
        return 2
    except CraError as err:
        print(err.render(), file=sys.stderr)
        return 1
    for line in notices:  # e.g. imported as a continuing task, and why
        print(line, file=sys.stderr)
    return write_spec(spec, args.output)
