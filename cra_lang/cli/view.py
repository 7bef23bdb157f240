"""`cra view SPEC`: one self-contained HTML page with the automaton drawn, a stepper and its
sizes per horizon (cra_lang/view).

Top level imports nothing heavy: `cra check` builds every subparser and must start fast.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cra_lang.cli.params import add_param_argument, overrides

HELP = "draw a spec as an HTML page with a stepper and its sizes per horizon"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="SPEC")
    add_param_argument(p)
    p.add_argument("--out", default=None, metavar="FILE",
                   help="the page to write (default: SPEC's name with .html, in the working "
                        "directory; '-' for standard output)")
    p.add_argument("--open", action="store_true", help="open the page in the web browser")
    p.add_argument("--trace", default="", metavar="TRACE",
                   help="start the stepper after this trace (as cra simulate --trace reads it)")
    p.add_argument("--horizon", type=int, default=None,
                   help="plot sizes up to this horizon (default: the spec's `horizon`)")
    p.add_argument("--max-states", type=int, default=None,
                   help="bound the search for reachable configurations, as cra analyze's "
                        "--max-states does (default 2,000,000)")


def _err(msg: str, code: int = 1) -> int:
    print(f"error: {msg}", file=sys.stderr)
    return code


def run(args: argparse.Namespace) -> int:
    from cra_lang.analysis.emulating_rm import DEFAULT_MAX_STATES
    from cra_lang.api import load_machine
    from cra_lang.machine.trace import TraceError, parse_trace
    from cra_lang.view.drawing import TooLargeToDraw, check_drawable
    from cra_lang.view.page import page
    from cra_lang.view.sizes import sizes
    from cra_lang.view.tables import TooLargeToStep

    if args.horizon is not None and args.horizon <= 0:
        return _err(f"--horizon must be a positive integer (got {args.horizon})", 2)
    if args.max_states is not None and args.max_states <= 0:
        return _err(f"--max-states must be a positive integer (got {args.max_states})", 2)
    out = args.out if args.out is not None else Path(args.file).with_suffix(".html").name
    if out != "-" and Path(out).is_dir():
        return _err(f"--out {out} is a directory; name the page's file", 2)
    m = load_machine(Path(args.file), params=overrides(args))
    try:
        check_drawable(m)  # before the search for the sizes, which may take a while
    except TooLargeToDraw as err:
        return _err(str(err))
    try:
        trace = parse_trace(m.alphabet, args.trace)
    except TraceError as err:
        return _err(f"--trace: {err}", 2)
    horizon = args.horizon if args.horizon is not None else m.horizon
    size, note = None, None
    if horizon is None:
        note = f"{args.file} declares no `horizon`: pass --horizon H to plot sizes up to H"
    else:
        try:
            size = sizes(m, horizon, args.max_states or DEFAULT_MAX_STATES)
        except ValueError as err:  # Γ overflows 64-bit counters at this horizon
            note = f"no sizes: {err}"
    try:
        html = page(m, args.file, trace, size, note)
    except (TooLargeToDraw, TooLargeToStep) as err:
        return _err(str(err))
    if out == "-":
        sys.stdout.write(html)
        return 0
    try:
        Path(out).write_text(html, encoding="utf-8")
    except OSError as err:
        return _err(f"cannot write --out {out}: {err.strerror or err}")
    print(f"wrote {out}")
    if args.open:
        import webbrowser

        if not webbrowser.open(Path(out).resolve().as_uri()):
            return _err(f"no web browser to open {out} with; open it yourself")
    return 0
