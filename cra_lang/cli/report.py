"""`cra report FILE --horizons 10:200:10 --out DIR`: complexity vs horizon (Figures 4.6-4.7).

Needs the `analysis` extra (matplotlib; radon unless --no-code): without it, one line naming
the pip install and exit 2.  Shows the horizon being analysed on stderr when it is a terminal.
"""

from __future__ import annotations

import argparse
import sys

from cra_lang.cli.progress import ProgressLine
from cra_lang.extras import EXIT_USAGE, require_extra

HELP = "write a complexity report (markdown, JSON, plots) over a sweep of horizons"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE")
    p.add_argument("--horizons", required=True, help="START:STOP:STEP (stop included) or a,b,c")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--max-states", type=int, default=None,
                   help="largest emulating RM to materialise (default 2,000,000)")
    p.add_argument("--no-code", action="store_true", help="skip radon cyclomatic complexity")


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    needs = ("matplotlib",) if args.no_code else ("matplotlib", "radon")
    if not require_extra(needs, "analysis", "cra report"):
        return EXIT_USAGE

    from cra_lang.analysis.emulating_rm import DEFAULT_MAX_STATES
    from cra_lang.analysis.report import parse_horizons, sweep, write_report
    from cra_lang.analysis.summary import AnalysisError
    from cra_lang.api import load_machine

    try:
        horizons = parse_horizons(args.horizons)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return EXIT_USAGE
    out = Path(args.out)
    if out.exists() and not out.is_dir():  # refused before the sweep, not after it
        print(f"error: --out {out} exists and is not a directory", file=sys.stderr)
        return EXIT_USAGE
    if args.max_states is not None and args.max_states <= 0:
        print("error: --max-states must be positive", file=sys.stderr)
        return EXIT_USAGE
    m = load_machine(Path(args.file))
    max_states = DEFAULT_MAX_STATES if args.max_states is None else args.max_states
    try:
        with ProgressLine("cra report") as line:
            rows = sweep(m, horizons, max_states, code=not args.no_code,
                         on_row=lambda i, n, h: line.say(f"horizon {h} ({i}/{n})"))
    except AnalysisError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2 if "horizon" in str(err) else 1
    command = (f"cra report {args.file} --horizons {args.horizons} --out {args.out}"
               + (f" --max-states {args.max_states}" if args.max_states else "")
               + (" --no-code" if args.no_code else ""))
    files = write_report(m, rows, out, command)
    for f in files:
        print(f"wrote {f}")
    return 0
