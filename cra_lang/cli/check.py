"""`cra check FILE...`: parse and statically check specs; exit 1 when any has an error.

Imports only the language core (lark, numpy), so it starts fast.
"""

from __future__ import annotations

import argparse
import json
import sys

from cra_lang.cli.params import add_param_argument, overrides
from cra_lang.lang.diagnostics import CraError, Diagnostic, render_all

HELP = "parse and statically check specs"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("files", nargs="+", metavar="FILE")
    p.add_argument("--format", choices=["text", "json"], default="text")
    p.add_argument("--werror", action="store_true", help="treat warnings as errors")
    add_param_argument(p)


def _diagnose(path: str, params: dict[str, int] | None = None):
    """(spec or None, sources, diagnostics, composition size report or None) of one file; a
    syntax error is a diagnostic too.  A composition is checked as its product spec."""
    from cra_lang.lang.check import check
    from cra_lang.lang.compose import is_composition
    from cra_lang.lang.parser import parse_file

    try:
        spec, text = parse_file(path, params)
    except CraError as err:
        return None, err.sources, list(err.diagnostics), None
    if is_composition(spec):
        return _diagnose_composition(spec, text)
    return spec, {spec.file: text}, check(spec), None


def _diagnose_composition(spec, text: str):
    """The product's errors and new warnings, after the parts' warnings; the size report."""
    from cra_lang.lang.check import check, in_report_order
    from cra_lang.lang.compose import compose, product_warnings

    try:
        composed = compose(spec, text)
    except CraError as err:
        return None, err.sources, list(err.diagnostics), None
    diags = check(composed.spec)
    diags = [d for d in diags if d.severity == "error"] + product_warnings(diags)
    return (composed.spec, composed.sources, in_report_order(diags) + composed.warnings,
            composed.report)


def _as_errors(diags: list[Diagnostic]) -> list[Diagnostic]:
    return [d if d.severity != "warning" else
            Diagnostic("error", d.message, d.location, d.notes, d.code) for d in diags]


def run(args: argparse.Namespace) -> int:
    results = []
    failed = False
    for path in args.files:
        spec, sources, diags, report = _diagnose(path, overrides(args))
        if args.werror:
            diags = _as_errors(diags)
        errors = [d for d in diags if d.severity == "error"]
        failed = failed or bool(errors)
        if args.format == "json":
            results.append({"file": path, "ok": not errors,
                            "diagnostics": [d.to_json() for d in diags]})
            if report is not None:
                results[-1]["composition"] = _report_json(report)
            continue
        if diags:
            print(render_all(diags, sources), file=sys.stderr)
        if not errors:
            n_rules = len(spec.transitions) if spec else 0
            n_states = len(spec.states) if spec else 0
            warn = sum(d.severity == "warning" for d in diags)
            extra = f", {warn} warning(s)" if warn else ""
            print(f"{path}: ok ({n_states} states, {n_rules} transitions{extra})")
            if report is not None:
                print(report.text(), end="")
    if args.format == "json":
        print(json.dumps(results if len(results) != 1 else results[0], indent=2))
    return 1 if failed else 0


def _report_json(report) -> dict:
    """A composition's size report as JSON (`cra check --format json`)."""
    from dataclasses import asdict

    return asdict(report)
