"""IR -> `.cra` text.  Used by `cra import-rm`, the analysis exports and round-trip tests.

The printer inserts parentheses by precedence, so `parse(print(spec))` gives the same IR (up to
locations).
"""

from __future__ import annotations

from cra_lang.lang import ir

_G_PREC = {ir.GOr: 1, ir.GAnd: 2, ir.GNot: 3}


def format_guard(g: ir.Guard | None, parent: int = 0) -> str:
    if g is None:
        return "otherwise"
    if isinstance(g, ir.GConst):
        return "true" if g.value else "false"
    if isinstance(g, ir.GProp):
        return g.name
    if isinstance(g, ir.GZero):
        return f"{g.counter} {'==' if g.is_zero else '!='} 0"
    prec = _G_PREC[type(g)]
    if isinstance(g, ir.GNot):
        s = "not " + format_guard(g.arg, prec)
    elif isinstance(g, ir.GAnd):
        s = " and ".join(format_guard(a, prec) for a in g.args)
    else:
        s = " or ".join(format_guard(a, prec) for a in g.args)
    return f"({s})" if prec < parent else s


_T_PREC = {"+": 1, "-": 1, "*": 2, "/": 2, "neg": 3, "^": 4}


def _num(v: float) -> str:
    return str(int(v)) if float(v).is_integer() and abs(v) < 1e15 else repr(float(v))


def format_term(t: ir.Term, parent: int = 0, right: bool = False) -> str:
    if isinstance(t, ir.TNum):
        return _num(t.value)
    if isinstance(t, ir.TFeature):
        return t.name if t.index is None else f"{t.name}[{t.index}]"
    if isinstance(t, ir.TCall):
        return f"{t.func}({', '.join(format_term(a) for a in t.args)})"
    if isinstance(t, ir.TUnary):
        prec = _T_PREC["neg"]
        s = "-" + format_term(t.arg, prec)
    else:
        prec = _T_PREC[t.op]
        if t.op == "^":
            s = f"{format_term(t.left, prec + 1)} ^ {format_term(t.right, prec, True)}"
        else:
            s = f"{format_term(t.left, prec)} {t.op} {format_term(t.right, prec + 1, True)}"
    return f"({s})" if prec < parent else s


def format_transition(t: ir.Transition, width: int = 0) -> str:
    head = f"{t.source} -> {t.target}".ljust(width)
    trig = "otherwise" if t.guard is None else "on " + format_guard(t.guard)
    parts = [head, trig]
    if t.updates:
        ups = ", ".join(f"{u.counter} {'+=' if u.amount >= 0 else '-='} {abs(u.amount)}"
                        for u in t.updates)
        parts.append("do " + ups)
    if t.reward is not None:
        parts.append("reward " + format_term(t.reward))
    return " ".join(parts)


def format_spec(spec: ir.Spec, header: str | None = None) -> str:
    """A clean spec: declarations in canonical order, then transitions grouped by source."""
    out: list[str] = []
    if header:
        out.extend(f"# {line}".rstrip() for line in header.splitlines())
    if spec.name:
        out.append(f"machine {spec.name}")
    if spec.horizon is not None:
        out.append(f"horizon {spec.horizon}")
    if spec.propositions:
        props = ", ".join(p.name for p in spec.propositions)
        out.append(f"propositions {props}{' exclusive' if spec.exclusive else ''}")
    if spec.counters:
        cs = ", ".join(c.name if c.initial == 0 else f"{c.name} = {c.initial}"
                       for c in spec.counters)
        out.append(f"counters {cs}")
    if spec.features:
        fs = []
        for f in spec.features:
            dim = f"[{f.dim}]" if f.dim is not None else ""
            fs.append(f"{f.name}{dim} in [{_num(f.low)}, {_num(f.high)}]")
        out.append("features " + ", ".join(fs))
    for kind, kw in (("normal", "states"), ("accept", "accept"), ("reject", "reject")):
        names = [s.name for s in spec.states if s.kind == kind]
        if names:
            out.append(f"{kw} {', '.join(names)}")
    if spec.start:
        out.append(f"start {spec.start}")
    out.append("")
    width = max((len(f"{t.source} -> {t.target}") for t in spec.transitions), default=0)
    for t in spec.transitions:
        out.append(format_transition(t, width))
    return "\n".join(out) + "\n"
