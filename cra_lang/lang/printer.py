"""IR -> `.cra` text.  Used by `cra import-rm`, the analysis exports and round-trip tests.

The printer inserts parentheses by precedence, so `parse(print(spec))` gives the same IR (up to
locations).
"""

from __future__ import annotations

from cra_lang.lang import ir

_G_PREC = {ir.GOr: 1, ir.GAnd: 2, ir.GNot: 3}
_ATOM = 100  # precedence of text that never needs parentheses

# The printers fold the tree bottom-up (`ir.fold`, no recursion): each node becomes its text and
# its precedence, and a parent wraps a child in parentheses when the child binds more loosely.


def _wrap(part: tuple[str, int], need: int) -> str:
    text, prec = part
    return f"({text})" if prec < need else text


def _guard_text(g: ir.Guard, parts: list[tuple[str, int]]) -> tuple[str, int]:
    if isinstance(g, ir.GConst):
        return ("true" if g.value else "false"), _ATOM
    if isinstance(g, ir.GProp):
        return g.name, _ATOM
    if isinstance(g, ir.GZero):
        return f"{g.counter} {'==' if g.is_zero else '!='} 0", _ATOM
    prec = _G_PREC[type(g)]
    if isinstance(g, ir.GNot):
        return "not " + _wrap(parts[0], prec), prec
    sep = " and " if isinstance(g, ir.GAnd) else " or "
    return sep.join(_wrap(p, prec) for p in parts), prec


def format_guard(g: ir.Guard | None) -> str:
    if g is None:
        return "otherwise"
    return ir.fold(g, ir.children, _guard_text)[0]


_T_PREC = {"+": 1, "-": 1, "*": 2, "/": 2, "neg": 3, "^": 4}


def _num(v: float) -> str:
    return str(int(v)) if float(v).is_integer() and abs(v) < 1e15 else repr(float(v))


def _term_text(t: ir.Term, parts: list[tuple[str, int]]) -> tuple[str, int]:
    if isinstance(t, ir.TNum):
        return _num(t.value), _ATOM
    if isinstance(t, ir.TFeature):
        return (t.name if t.index is None else f"{t.name}[{t.index}]"), _ATOM
    if isinstance(t, ir.TCall):
        return f"{t.func}({', '.join(p[0] for p in parts)})", _ATOM
    if isinstance(t, ir.TUnary):
        prec = _T_PREC["neg"]
        return "-" + _wrap(parts[0], prec), prec
    if isinstance(t, ir.TNary):
        prec = _T_PREC[t.ops[0]]
        pieces = [_wrap(parts[0], prec)]
        for op, part in zip(t.ops, parts[1:], strict=True):
            pieces.append(f"{op} {_wrap(part, prec + 1)}")
        return " ".join(pieces), prec
    prec = _T_PREC[t.op]
    if t.op == "^":
        return f"{_wrap(parts[0], prec + 1)} ^ {_wrap(parts[1], prec)}", prec
    return f"{_wrap(parts[0], prec)} {t.op} {_wrap(parts[1], prec + 1)}", prec


def format_term(t: ir.Term) -> str:
    return ir.fold(t, ir.children, _term_text)[0]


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
