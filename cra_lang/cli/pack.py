"""`cra pack`: fold a study's finished curve files into one compressed file, or back.

A study of a thousand runs is a thousand `seed_N.json` files; packed, it is one
`curves.jsonl.xz` of about a tenth of their size, which is what `cra plot`, `cra train
--resume`, the summaries and `scripts/experiments/table.py` read as they read loose files
(`cra_lang/experiments/results.py`).  Runs added later by `--resume` are written loose;
packing again folds them in.  Nothing is removed before the new pack has been read back.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

HELP = "pack a study's curve files into curves.jsonl.xz (or --unpack them)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("dirs", nargs="+", metavar="DIR", help="`cra train` output directories")
    p.add_argument("--unpack", action="store_true",
                   help="write the packed curves back as seed files and remove the pack")


def run(args: argparse.Namespace) -> int:
    from cra_lang.experiments.config import ExperimentError
    from cra_lang.experiments.results import PACK, pack_study, unpack_study

    code = 0
    for d in map(Path, args.dirs):
        if not (d / "config.json").is_file():
            print(f"error: {d} is not a `cra train` directory (no config.json)",
                  file=sys.stderr)
            code = 1
            continue
        try:
            if args.unpack:
                print(f"{d}: {unpack_study(d)} curve files written, {PACK} removed")
            else:
                n, removed = pack_study(d)
                print(f"{d}: {n} curves in {PACK}, {removed} loose files folded in")
        except ExperimentError as err:
            print(f"error: {err}", file=sys.stderr)
            code = 1
        except OSError as err:
            print(f"error: cannot write {err.filename or d}: {err.strerror}", file=sys.stderr)
            code = 1
    return code
