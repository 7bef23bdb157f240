"""A direct interpreter of the IR: slow and obviously correct, used only by tests.

It evaluates guards by walking the IR for one label and one counter vector, with no tables, no
alphabet indices and no zero-pattern bitmasks, so it shares no code with the compiler beyond
the IR itself.
"""

from __future__ import annotations

from cra_lang.lang import ir


def holds(g: ir.Guard, props: frozenset[str], counters: dict[str, int]) -> bool:
    if isinstance(g, ir.GConst):
        return g.value
    if isinstance(g, ir.GProp):
        return g.name in props
    if isinstance(g, ir.GZero):
        return (counters[g.counter] == 0) == g.is_zero
    if isinstance(g, ir.GNot):
        return not holds(g.arg, props, counters)
    if isinstance(g, ir.GAnd):
        return all(holds(a, props, counters) for a in g.args)
    return any(holds(a, props, counters) for a in g.args)


def constant(t: ir.Term | None) -> float:
    if t is None:
        return 0.0
    if isinstance(t, ir.TNum):
        return t.value
    if isinstance(t, ir.TUnary):
        return -constant(t.arg)
    if isinstance(t, ir.TBinary):
        a, b = constant(t.left), constant(t.right)
        return {"+": a + b, "-": a - b, "*": a * b, "/": a / b, "^": a**b}[t.op]
    raise ValueError("the interpreter handles constant rewards only")


class Interpreter:
    def __init__(self, spec: ir.Spec):
        self.spec = spec
        self.kind = {s.name: s.kind for s in spec.states}

    def initial(self) -> tuple[str, dict[str, int]]:
        return self.spec.start, {c.name: c.initial for c in self.spec.counters}  # type: ignore

    def step(self, state: str, counters: dict[str, int], props: frozenset[str]
             ) -> tuple[str, dict[str, int], float]:
        if self.kind[state] != "normal":
            return state, dict(counters), 0.0
        rules = [t for t in self.spec.transitions if t.source == state]
        fired = [t for t in rules if t.guard is not None and holds(t.guard, props, counters)]
        assert len(fired) <= 1, f"non-deterministic at {state} on {props}"
        if not fired:
            fired = [t for t in rules if t.guard is None]
        assert fired, f"incomplete at {state} on {props} {counters}"
        t = fired[0]
        nxt = dict(counters)
        for u in t.updates:
            nxt[u.counter] += u.amount
        return t.target, nxt, constant(t.reward)
