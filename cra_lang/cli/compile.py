"""`cra compile FILE [--emit summary|json|dot|python] [-o OUT]`: compile a spec and emit it."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from cra_lang.cli.params import add_param_argument, overrides

HELP = "compile a spec and emit it"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE")
    p.add_argument("--emit", choices=["summary", "json", "dot", "python", "cra"],
                   default="summary",
                   help="cra: the checked spec printed as .cra (a composition as its product)")
    p.add_argument("-o", "--output", metavar="OUT")
    add_param_argument(p)


def emit(m, kind: str) -> str:
    """The compiled machine as text of one kind."""
    if kind == "json":
        from cra_lang.emit.json import machine_to_dict

        return json.dumps(machine_to_dict(m), indent=2) + "\n"
    if kind == "dot":
        from cra_lang.emit.dot import machine_to_dot

        return machine_to_dot(m)
    if kind == "python":
        from cra_lang.emit.python import machine_to_python

        return machine_to_python(m)
    return summary(m)


def _of_kind(m, kind: str) -> list[str]:
    return [s for s, k in zip(m.states, m.kinds, strict=True) if k == kind]


def summary(m) -> str:
    lines = [
        f"machine {m.name}",
        f"  propositions : {', '.join(m.propositions) or '(none)'}"
        f"{' (exclusive)' if m.alphabet.exclusive else ''}; alphabet size {m.num_labels}",
        f"  counters     : {', '.join(m.counters) or '(none)'}",
        f"  states       : {len(m.states)} ({', '.join(m.states)})",
        f"  start        : {m.states[m.start]}",
        f"  accept       : {', '.join(_of_kind(m, 'accept'))}",
        f"  reject       : {', '.join(_of_kind(m, 'reject'))}",
        f"  transitions  : {len(m.rules)} rules; table {'x'.join(map(str, m.next_state.shape))}"
        f" (state x label x zero-pattern)",
        f"  rewards      : {', '.join(r.text for r in m.rewards)}"
        f"{' (constant: CCRA)' if m.is_constant else ''}",
        f"  horizon      : {m.horizon if m.horizon is not None else '(not set)'}",
    ]
    if m.continuing:
        lines.append("  continuing   : success when the return "
                     + (f">= {m.success_return:g}" if m.success_return is not None else "> 0"))
    if m.params:
        lines.append(f"  params       : {', '.join(f'{k} = {v}' for k, v in m.params.items())}")
    return "\n".join(lines) + "\n"


def run(args: argparse.Namespace) -> int:
    from cra_lang.api import compile as compile_spec
    from cra_lang.api import load_with_report

    spec, report = load_with_report(Path(args.file), params=overrides(args))
    if args.emit == "cra":
        from cra_lang.lang.printer import format_spec

        text = format_spec(spec)
    else:
        text = emit(compile_spec(spec), args.emit)
    if report is not None:  # a composition: its size report, where it cannot spoil the output
        if args.emit == "summary":
            text += report.text()
        else:
            sys.stderr.write(report.text())
    if args.output:
        try:
            Path(args.output).write_text(text, encoding="utf-8")
        except OSError as err:
            print(f"error: cannot write {args.output}: {err.strerror}", file=sys.stderr)
            return 1
    else:
        sys.stdout.write(text)
    return 0
