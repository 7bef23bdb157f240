"""`cra plot`: success rate against environment steps, one line per algorithm, 95% CI bands.

Needs matplotlib (the `rl` extra); without it, one line naming the pip install and exit 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cra_lang.extras import EXIT_USAGE, require_extra

HELP = "plot learning curves of a `cra train` output directory"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("dir", metavar="DIR", help="a `cra train` output directory")
    p.add_argument("--out", required=True, metavar="FILE", help="FILE.png or FILE.svg")
    p.add_argument("--metric", default="success",
                   choices=["success", "eval_return", "eval_length", "flux"])
    p.add_argument("--title", default=None)


def run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if out.suffix.lower() not in (".png", ".svg"):
        print(f"error: --out must end in .png or .svg, not {out.suffix or '(none)'}",
              file=sys.stderr)
        return EXIT_USAGE
    if not require_extra(("matplotlib",), "rl", "cra plot"):
        return EXIT_USAGE
    from cra_lang.experiments.plots import PlotError, plot_experiment

    try:
        n = plot_experiment(Path(args.dir), out, metric=args.metric, title=args.title)
    except PlotError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(f"{out}: {n} algorithm(s)")
    return 0
