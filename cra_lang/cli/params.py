"""The `--param NAME=VALUE` flag shared by check, compile, simulate, analyze and train.

Parsing the flag's text is argparse's job (a malformed value is a one-line usage error, exit
2); whether the spec declares the name is only known once it is parsed, so an unknown name
raises `lang.params.ParamUsageError`, which `cli.main` turns into one line and exit 2.  A value
outside the declared range is a located error at the `param` declaration (exit 1).
"""

from __future__ import annotations

import argparse
import itertools

from cra_lang.lang.params import ParamUsageError, parse_assignment

HELP = ("set a spec parameter (`param NAME = ...`) for this run; repeatable")
SWEEP_HELP = ("set a spec parameter; repeatable; NAME=V1,V2,... sweeps it: one output folder "
              "per value (OUT/NAME=V/) and one summary table (several sweeps: every "
              "combination)")


def _single(text: str) -> tuple[str, list[int]]:
    try:
        name, values = parse_assignment(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None
    if len(values) != 1:
        raise argparse.ArgumentTypeError(f"--param {text!r}: one value per parameter here "
                                         f"(sweeps are for `cra train`)")
    return name, values


def _sweep(text: str) -> tuple[str, list[int]]:
    try:
        return parse_assignment(text)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err)) from None


def add_param_argument(p: argparse.ArgumentParser, sweep: bool = False) -> None:
    """`--param NAME=VALUE` (repeatable); with `sweep`, `NAME=V1,V2,...` too."""
    p.add_argument("--param", action="append", default=[], dest="params",
                   type=_sweep if sweep else _single, metavar="NAME=VALUE",
                   help=SWEEP_HELP if sweep else HELP)


def _merged(items: list[tuple[str, list[int]]]) -> dict[str, list[int]]:
    out: dict[str, list[int]] = {}
    for name, values in items:
        if name in out:
            raise ParamUsageError(f"--param {name} is given twice")
        out[name] = values
    return out


def overrides(args: argparse.Namespace) -> dict[str, int]:
    """The single-valued `--param` overrides of a command, as {name: value}."""
    return {name: values[0] for name, values in _merged(getattr(args, "params", [])).items()}


def grid(args: argparse.Namespace) -> list[dict[str, int]]:
    """Every combination of the swept values, in flag order; [{}] without `--param`."""
    merged = _merged(getattr(args, "params", []))
    names = list(merged)
    return [dict(zip(names, combo, strict=True))
            for combo in itertools.product(*(merged[n] for n in names))]


def folder_name(point: dict[str, int]) -> str:
    """`N=3` or `N=3,M=1`: the sub-folder of one point of a sweep."""
    return ",".join(f"{k}={v}" for k, v in point.items())
