"""`cra analyze`: Γ, reachable configurations, the emulating RM and complexity of one spec.

Top level imports nothing heavy: `cra check` builds every subparser and must start fast.
"""

from __future__ import annotations

import argparse
import json
import sys

from cra_lang.cli.params import add_param_argument, overrides

HELP = "analyse a spec: Γ, reachable configurations, emulating RM, complexity"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("file", metavar="FILE")
    add_param_argument(p)
    p.add_argument("--horizon", type=int, default=None,
                   help="episode length H (default: the spec's `horizon`)")
    p.add_argument("--json", action="store_true", help="print the numbers as JSON")
    p.add_argument("--emulate-rm", metavar="OUT",
                   help="write the emulating RM: .cra spec, .txt reward_machines format, .dot")
    p.add_argument("--trap-state", metavar="OUT", help="write the trap-state CRA: .cra or .dot")
    p.add_argument("--penalty", type=float, default=None,
                   help="per-step penalty p of the trap state (default -1, Figure 6.4)")
    p.add_argument("--graph", metavar="OUT",
                   help="write the configuration graph (Definition 5): .dot or .graphml")
    p.add_argument("--max-states", type=int, default=None,
                   help="materialise the emulating RM only up to this many states "
                   "(default 2,000,000); beyond it only the closed forms are reported. It "
                   "bounds the work too: when the closed-form bound on configurations exceeds "
                   "it, the search stops after max(1000, N/2000) breadth-first layers")
    p.add_argument("--no-code", action="store_true",
                   help="skip emitting and measuring Python code (radon cyclomatic complexity)")


def _err(msg: str, code: int = 1) -> int:
    print(f"error: {msg}", file=sys.stderr)
    return code


class _Progress:
    """A one-line progress report on stderr for long searches, at most twice a second."""

    def __init__(self, horizon: int):
        import time

        self.horizon, self.clock = horizon, time.monotonic
        self.start = self.last = self.clock()
        self.shown = False

    def __call__(self, depth: int, total: int) -> None:
        now = self.clock()
        if now - self.last < 0.5 or now - self.start < 1.0:
            return
        self.last, self.shown = now, True
        print(f"\ranalyze: depth {depth:,} of {self.horizon:,}, {total:,} configurations",
              end="", file=sys.stderr, flush=True)

    def close(self) -> None:
        if self.shown:
            print("\r\033[K", end="", file=sys.stderr, flush=True)


def _write(path: str, text: str) -> None:
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)


def _fmt(n: int | None) -> str:
    if n is None:
        return "-"
    s = f"{n:,}"
    return s if len(s) <= 24 else f"{n:.3e}"


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from cra_lang.analysis.emulating_rm import DEFAULT_MAX_STATES
    from cra_lang.analysis.summary import AnalysisError, analyze
    from cra_lang.api import load_machine
    from cra_lang.extras import EXIT_USAGE, require_extra

    if not args.no_code and not require_extra(("radon",), "analysis",
                                              "cra analyze (or pass --no-code)"):
        return EXIT_USAGE
    m = load_machine(Path(args.file), params=overrides(args))
    horizon = args.horizon if args.horizon is not None else m.horizon
    if horizon is None:
        return _err(f"{args.file} declares no `horizon`; pass --horizon H", 2)
    max_states = args.max_states if args.max_states is not None else DEFAULT_MAX_STATES
    if max_states <= 0:
        return _err("--max-states must be positive", 2)
    progress = _Progress(horizon) if sys.stderr.isatty() else None
    try:
        info, rm = analyze(m, horizon, max_states, code=not args.no_code, progress=progress)
    except AnalysisError as err:
        return _err(str(err), 2 if "horizon" in str(err) else 1)
    finally:
        if progress is not None:
            progress.close()
    written: list[str] = []
    try:
        if args.emulate_rm:
            if rm is None:
                return _err(f"the emulating RM has more than {max_states:,} states; raise "
                            f"--max-states or lower --horizon to export it")
            if not m.continuing and not info.get("accepting_reachable_within_horizon"):
                return _err(f"no accepting terminal is reachable within {horizon} steps, so "
                            f"the emulating RM would have no accepting state; raise --horizon")
            _export_rm(rm, args.emulate_rm)
            written.append(args.emulate_rm)
        if args.trap_state:
            _export_trap(m, args.trap_state, args.penalty)
            written.append(args.trap_state)
        if args.graph:
            if rm is None:
                return _err(f"more than {max_states:,} configurations: the graph is too large")
            from cra_lang.analysis.config_graph import write_graph

            write_graph(rm, args.graph)
            written.append(args.graph)
    except OSError as err:  # the file the flag names, in words (not "[Errno 2] ...")
        return _err(f"cannot write {err.filename or 'the output'}: {err.strerror or err}")
    except ValueError as err:
        return _err(str(err))
    if args.json:
        info["written"] = written
        print(json.dumps(info, indent=2))
        return 0
    _print(info)
    for w in written:
        print(f"wrote {w}")
    return 0


def _export_rm(rm, path: str) -> None:
    from cra_lang.emit.dot import machine_to_dot
    from cra_lang.emit.rm_text import machine_to_rm_text
    from cra_lang.emit.spec import machine_to_spec

    header = (f"Emulating reward machine of '{rm.cra.name}' within horizon {rm.horizon} "
              f"(Bester 2024, Theorem 5),\nmade by `cra analyze --emulate-rm`.  State "
              f"u__c1_c2 is configuration <u, c>; m3 means -3.\nTransitions beyond the "
              f"horizon are cut to self-loops ({int(rm.cut.sum())} of them).")
    machine = rm.machine(rules=True)
    if path.endswith(".cra"):
        text = machine_to_spec(machine, header)
    elif path.endswith(".txt"):
        text = machine_to_rm_text(machine, header)
    elif path.endswith(".dot"):
        text = machine_to_dot(machine)
    else:
        raise ValueError(f"--emulate-rm {path!r}: use a .cra, .txt or .dot file name")
    _write(path, text)


def _export_trap(m, path: str, penalty: float | None) -> None:
    from cra_lang.analysis.trap_state import DEFAULT_PENALTY, trap_state_machine, trap_state_spec
    from cra_lang.emit.dot import machine_to_dot

    p = DEFAULT_PENALTY if penalty is None else penalty
    if path.endswith(".cra"):
        text = trap_state_spec(m, p)
    elif path.endswith(".dot"):
        text = machine_to_dot(trap_state_machine(m, p))
    else:
        raise ValueError(f"--trap-state {path!r}: use a .cra or .dot file name")
    _write(path, text)


def _print(info: dict) -> None:
    c, r = info["cra"], info["emulating_rm"]
    print(f"{info['spec']}: horizon {info['horizon']}, Γ = {info['gamma_bound']:,}, "
          f"reachable configurations {_fmt(info['reachable_configurations'])}")
    if not r["materialised"]:
        why = r.get("not_materialised_reason") or (f"more than {r['max_states']:,} states "
                                                   f"(--max-states)")
        print(f"  emulating RM not materialised: {why}; closed forms only")
    print(f"  {'':<14}{'states':>14}{'transitions':>16}{'rules':>10}{'McCabe':>10}"
          f"{'cyclomatic':>12}")
    print(f"  {'CRA':<14}{_fmt(c['states']):>14}{_fmt(c['transitions']):>16}"
          f"{_fmt(c['rules']):>10}{_fmt(c['mccabe']):>10}{_fmt(c['cyclomatic']):>12}")
    print(f"  {'emulating RM':<14}{_fmt(r['states']):>14}{_fmt(r['transitions']):>16}"
          f"{_fmt(r['rules']):>10}{_fmt(r['mccabe']):>10}{_fmt(r['cyclomatic']):>12}")
    print(f"  {'closed form':<14}{_fmt(r['states_formula']):>14}"
          f"{_fmt(r['transitions_formula']):>16}   (Theorems 6-7: |U∪F|(Γ+1)^k, |U|(Γ+1)^k|Σ|)")
