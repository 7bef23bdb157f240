"""Notebook display: a Spec or a Machine shows as its drawing and stepper; `Stepper` a trace.

Jupyter asks an object for `_repr_mimebundle_` / `_repr_html_` (the rich display protocol).
`Machine` and `Spec` answer with the bundles made here: the interactive widget as text/html
(the same as `cra view`'s page, without the sizes plot, which may take a search), the bare
drawing as image/svg+xml for front ends that show no HTML, and a one-line text/plain.  The
widget's drawing and status are static HTML, so a notebook shown without running its scripts
(nbviewer, GitHub) still shows the automaton and the trace's last step.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

from cra_lang.machine.machine import Machine
from cra_lang.machine.trace import Step, parse_trace, run_trace
from cra_lang.view.drawing import TooLargeToDraw, draw
from cra_lang.view.page import counters_text, fragment, js_number, totals, verdict
from cra_lang.view.tables import TooLargeToStep

if TYPE_CHECKING:
    from cra_lang.lang.ir import Spec


def summary(m: Machine) -> str:
    return (f"<Machine {m.name!r}: {m.num_states} states, {len(m.rules)} rules, "
            f"{m.num_counters} counters, {m.num_labels} labels>")


def machine_bundle(m: Machine, trace: Sequence[int] = ()) -> dict[str, str]:
    """text/html (the widget), image/svg+xml (the drawing) and text/plain of `m`; only the
    text, saying why, for a machine too large to draw or to step in a page."""
    try:
        return {"text/html": fragment(m, trace), "image/svg+xml": draw(m).svg,
                "text/plain": summary(m)}
    except (TooLargeToDraw, TooLargeToStep) as err:
        return {"text/plain": f"{summary(m)} ({err})"}


def _compiled(spec: Spec) -> Machine | None:
    """The spec's machine, or None when it does not compile (a spec loaded with errors)."""
    from cra_lang.machine.lower import lower

    try:
        return lower(spec)
    except Exception:  # a spec with errors (load(strict=False)): the plain repr is shown
        return None


def spec_bundle(spec: Spec) -> dict[str, str] | None:
    m = _compiled(spec)
    return None if m is None else machine_bundle(m)


class Stepper:
    """A machine stepped through a trace, displayed as its drawing with the last step marked.

    `Stepper(m, "A A B")` (m a Machine or a Spec) steps like `cra simulate --trace`; `step`
    adds tokens.  Feature rewards stay terms (`reward` None on their steps).  In a notebook it
    shows the widget at the end of the trace, its stepper ready to go on.
    """

    def __init__(self, machine: Machine | Spec, trace: str = "") -> None:
        if not isinstance(machine, Machine):
            compiled = _compiled(machine)
            if compiled is None:
                raise ValueError("the spec has errors and does not compile")
            machine = compiled
        self.machine: Machine = machine
        self.labels: list[int] = []
        self.steps: list[Step] = []
        self.left = 0
        self.step(trace)

    def step(self, trace: str) -> Stepper:
        """Step on the tokens of `trace` (TraceError for a bad token); returns self."""
        self.labels += parse_trace(self.machine.alphabet, trace)
        self.steps, self.left = run_trace(self.machine, self.labels, feature_terms=True)
        self.labels = self.labels[:len(self.steps)]
        return self

    @property
    def state(self) -> str:
        return self.machine.states[self.steps[-1].state if self.steps else self.machine.start]

    @property
    def counters(self) -> dict[str, int]:
        cs = self.steps[-1].counters if self.steps else self.machine.initial()[1]
        return dict(zip(self.machine.counters, cs, strict=True))

    @property
    def reward(self) -> float:
        """The constant rewards so far (feature terms are in `terms`)."""
        return totals(self.machine, self.steps)[0]

    @property
    def terms(self) -> list[tuple[str, int]]:
        return totals(self.machine, self.steps)[1]

    @property
    def done(self) -> bool:
        return bool(self.steps) and self.steps[-1].terminal

    def to_json(self) -> list[dict[str, Any]]:
        """The steps as `cra simulate --json` prints them."""
        m = self.machine
        return [{"label": m.alphabet.format(s.label), "state": m.states[s.state],
                 "counters": dict(zip(m.counters, s.counters, strict=True)),
                 "reward": s.reward, "terminal": s.terminal} for s in self.steps]

    def __repr__(self) -> str:
        m = self.machine
        u = self.steps[-1].state if self.steps else m.start
        total, terms = totals(m, self.steps)
        cs = self.steps[-1].counters if self.steps else m.initial()[1]
        return (f"<Stepper {m.name!r}: {len(self.steps)} steps, state {self.state}, counters "
                f"{counters_text(m, cs)}, reward {js_number(total)}"
                + "".join(f" + {n} x [{t}]" for t, n in terms)
                + f", {verdict(m, u, total, terms)}>")

    def _repr_mimebundle_(self, include: Any = None, exclude: Any = None) -> dict[str, str]:
        m = self.machine
        u = self.steps[-1].state if self.steps else None
        rule = self.steps[-1].rule if self.steps else None
        return {"text/html": fragment(m, self.labels),
                "image/svg+xml": draw(m, current=u, taken=rule).svg, "text/plain": repr(self)}

    def _repr_html_(self) -> str:
        return fragment(self.machine, self.labels)
