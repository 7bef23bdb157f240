"""The `cra` command line.  Exit codes: 0 ok, 1 the spec or the input has errors, 2 usage.

`cra check` and `cra compile` import only the language core (lark, numpy): no torch, gymnasium
or matplotlib on their path, so they start fast.  Other subcommands live in
`cra_lang.cli.<name>` and are registered in `EXTRA_COMMANDS`.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import sys
from pathlib import Path

from cra_lang.lang.diagnostics import CraError, render_all

EXTRA_COMMANDS = ("import_rm", "analyze", "report", "diff", "train", "plot", "bench")


def _load_with_diagnostics(path: str, fmt: str = "text"):
    """Parse + check one file; returns (spec, text, diagnostics) or raises CraError."""
    from cra_lang.lang.check import check
    from cra_lang.lang.parser import parse_file

    spec, text = parse_file(path)
    return spec, text, check(spec)


def cmd_check(args: argparse.Namespace) -> int:
    results = []
    failed = False
    for path in args.files:
        try:
            spec, text, diags = _load_with_diagnostics(path)
            sources = {spec.file: text}
        except CraError as err:
            diags, sources, spec = list(err.diagnostics), err.sources, None
        if args.werror:
            diags = [d if d.severity != "warning" else
                     type(d)("error", d.message, d.location, d.notes, d.code) for d in diags]
        errors = [d for d in diags if d.severity == "error"]
        failed = failed or bool(errors)
        if args.format == "json":
            results.append({"file": path, "ok": not errors,
                            "diagnostics": [d.to_json() for d in diags]})
            continue
        if diags:
            print(render_all(diags, sources), file=sys.stderr)
        if not errors:
            n_rules = len(spec.transitions) if spec else 0
            n_states = len(spec.states) if spec else 0
            warn = sum(d.severity == "warning" for d in diags)
            extra = f", {warn} warning(s)" if warn else ""
            print(f"{path}: ok ({n_states} states, {n_rules} transitions{extra})")
    if args.format == "json":
        print(json.dumps(results if len(results) != 1 else results[0], indent=2))
    return 1 if failed else 0


def _machine(path: str):
    from cra_lang.api import load_machine

    return load_machine(Path(path))


def cmd_compile(args: argparse.Namespace) -> int:
    m = _machine(args.file)
    if args.emit == "json":
        from cra_lang.emit.json import machine_to_dict

        text = json.dumps(machine_to_dict(m), indent=2) + "\n"
    elif args.emit == "dot":
        from cra_lang.emit.dot import machine_to_dot

        text = machine_to_dot(m)
    elif args.emit == "python":
        from cra_lang.emit.python import machine_to_python

        text = machine_to_python(m)
    else:
        text = _summary(m)
    if args.output:
        Path(args.output).write_text(text, encoding="utf-8")
    else:
        sys.stdout.write(text)
    return 0


def _of_kind(m, kind: str) -> list[str]:
    return [s for s, k in zip(m.states, m.kinds, strict=True) if k == kind]


def _summary(m) -> str:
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
    return "\n".join(lines) + "\n"


def cmd_simulate(args: argparse.Namespace) -> int:
    m = _machine(args.file)
    tokens = args.trace.split()
    labels = []
    for pos, tok in enumerate(tokens, 1):
        try:
            labels.append(m.alphabet.parse_token(tok))
        except ValueError as err:
            print(f"error: trace token {pos} {tok!r}: {err}", file=sys.stderr)
            return 1
    u, c = m.initial()
    steps = []
    for i, lab in enumerate(labels):
        rid_needs_features = False
        nu, nc, _ = u, c, 0.0
        try:
            nu, nc, r = m.step(u, c, lab)
        except ValueError as err:
            rid_needs_features = True
            msg = str(err)
        if rid_needs_features:
            print(f"error: step {i + 1}: {msg}; `cra simulate` steps constant rewards only",
                  file=sys.stderr)
            return 1
        steps.append({"label": m.alphabet.format(lab), "state": m.states[nu],
                      "counters": dict(zip(m.counters, nc, strict=True)), "reward": r,
                      "terminal": bool(m.terminal[nu])})
        u, c = nu, nc
        if m.terminal[u]:
            if i + 1 < len(labels):
                print(f"note: a terminal state was reached at step {i + 1}; "
                      f"{len(labels) - i - 1} remaining token(s) ignored", file=sys.stderr)
            break
    if args.json:
        print(json.dumps(steps, indent=2))
        return 0
    start = m.initial()
    cs = ", ".join(f"{k}={v}" for k, v in zip(m.counters, start[1], strict=True))
    print(f"{'step':>4}  {'label':<10} {'state':<12} {'counters':<20} {'reward':>8}  terminal")
    print(f"{0:>4}  {'':<10} {m.states[start[0]]:<12} {cs:<20} {'':>8}")
    total = 0.0
    for i, s in enumerate(steps, 1):
        cs = ", ".join(f"{k}={v}" for k, v in s["counters"].items())
        term = {"accept": "accept", "reject": "reject"}.get(m.kinds[m.state_index(s["state"])],
                                                            "")
        print(f"{i:>4}  {s['label']:<10} {s['state']:<12} {cs:<20} {s['reward']:>8g}  {term}")
        total += s["reward"]
    print(f"return {total:g}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="cra", description="Counting reward automata: check, "
                                "compile, analyse and train on .cra specs.")
    p.add_argument("--version", action="version", version="cra-lang 0.1.0")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    c = sub.add_parser("check", help="parse and statically check specs")
    c.add_argument("files", nargs="+", metavar="FILE")
    c.add_argument("--format", choices=["text", "json"], default="text")
    c.add_argument("--werror", action="store_true", help="treat warnings as errors")
    c.set_defaults(func=cmd_check)

    c = sub.add_parser("compile", help="compile a spec and emit it")
    c.add_argument("file", metavar="FILE")
    c.add_argument("--emit", choices=["summary", "json", "dot", "python"], default="summary")
    c.add_argument("-o", "--output", metavar="OUT")
    c.set_defaults(func=cmd_compile)

    c = sub.add_parser("simulate", help="step a spec through a label trace")
    c.add_argument("file", metavar="FILE")
    c.add_argument("--trace", required=True,
                   help="space-separated labels: '-' for none, props joined by '+'")
    c.add_argument("--json", action="store_true")
    c.set_defaults(func=cmd_simulate)

    for name in EXTRA_COMMANDS:
        try:
            mod = importlib.import_module(f"cra_lang.cli.{name}")
        except ModuleNotFoundError as err:
            if err.name != f"cra_lang.cli.{name}":
                raise
            continue
        sp = sub.add_parser(name.replace("_", "-"), help=mod.HELP)
        mod.add_arguments(sp)
        sp.set_defaults(func=mod.run)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except CraError as err:
        print(err.render(), file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except Exception as err:  # never a traceback for users unless asked for
        if os.environ.get("CRA_DEBUG"):
            raise
        print(f"internal error: {type(err).__name__}: {err}\n"
              f"(set CRA_DEBUG=1 for a traceback and please report it)", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
