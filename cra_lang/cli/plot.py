"""`cra plot`: success rate against environment steps, one line per algorithm, CI bands."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HELP = "plot learning curves of a `cra train` output directory"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("dir", metavar="DIR", help="a `cra train` output directory")
    p.add_argument("--out", required=True, metavar="FILE", help="FILE.png or FILE.svg")
    p.add_argument("--metric", default="success",
                   choices=["success", "eval_return", "eval_length", "flux"])
    p.add_argument("--title", default=None)


def run(args: argparse.Namespace) -> int:
    from cra_lang.experiments.plots import PlotError, plot_experiment

    out = Path(args.out)
    if out.suffix.lower() not in (".png", ".svg"):
        print(f"error: --out must end in .png or .svg, not {out.suffix or '(none)'}",
              file=sys.stderr)
        return 2
    try:
        n = plot_experiment(Path(args.dir), out, metric=args.metric, title=args.title)
    except PlotError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(f"{out}: {n} algorithm(s)")
    return 0
