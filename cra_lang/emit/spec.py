"""Machine -> `.cra` text: exports of derived machines (emulating RM, trap state).

Derived machines exist only as `Machine`s, so this builds the IR of a spec from the machine (its
declarations, and one transition per `Rule`) and prints it with `lang.printer`.  A rule keeps
its guard and reward as `.cra` text only, so those pass through as `printer.Verbatim` leaves.
Guarded rules come first and `otherwise` rules last, the order `lower` gives them, so
re-loading the text gives the same tables.
"""

from __future__ import annotations

from dataclasses import replace

from cra_lang.lang import ir
from cra_lang.lang.diagnostics import UNKNOWN
from cra_lang.lang.printer import COMPACT, Verbatim, format_spec
from cra_lang.machine.machine import Machine, Rule

EXPORT = replace(COMPACT, align="none")
"""The layout of the exports: the compact layout, one space after each `u -> v`."""


def _transition(m: Machine, r: Rule) -> ir.Transition:
    names = m.states
    updates = tuple(ir.Update(m.counters[i], int(a), UNKNOWN) for i, a in r.updates)
    text = m.rewards[r.reward].text
    return ir.Transition(
        source=names[r.source], target=names[r.target],
        guard=None if r.guard == "otherwise" else Verbatim(r.guard),  # type: ignore[arg-type]
        updates=updates, reward=None if text == "0" else Verbatim(text),  # type: ignore[arg-type]
        loc=UNKNOWN, source_loc=UNKNOWN, target_loc=UNKNOWN)


def machine_to_ir(m: Machine) -> ir.Spec:
    """The spec of a machine, as IR (locations unknown: it was never written down)."""
    rules = sorted(m.rules, key=lambda r: (r.source, r.guard == "otherwise"))
    return ir.Spec(
        file="<machine>", name=m.name, horizon=m.horizon, start=m.states[m.start],
        exclusive=m.alphabet.exclusive,
        propositions=tuple(ir.PropositionDecl(p, UNKNOWN) for p in m.propositions),
        counters=tuple(ir.CounterDecl(c, int(v), UNKNOWN)
                       for c, v in zip(m.counters, m.initial_counters, strict=True)),
        features=tuple(ir.FeatureDecl(name, dim, lo, hi, UNKNOWN)
                       for name, (dim, lo, hi) in m.features.items()),
        states=tuple(ir.StateDecl(n, k, UNKNOWN)  # type: ignore[arg-type]
                     for n, k in zip(m.states, m.kinds, strict=True)),
        transitions=tuple(_transition(m, r) for r in rules),
        settings=(), loc=UNKNOWN,
        continuing=ir.Continuing(m.success_return, UNKNOWN) if m.continuing else None)


def machine_to_spec(m: Machine, header: str | None = None) -> str:
    """The machine as `.cra` text, `header` as leading comment lines."""
    return format_spec(machine_to_ir(m), header, layout=EXPORT)
