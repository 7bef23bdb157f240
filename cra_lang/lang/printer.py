"""IR -> `.cra` text: the one printer of `.cra` text in the package.

Every `.cra` text the tools write comes from here: `cra import-rm` (`rm_front` builds IR nodes),
the exports of derived machines (`emit/spec` builds IR nodes from a `Machine`), the rule texts
that `lower` keeps for the emitters, and the round-trip tests.  The printer inserts parentheses
by precedence, so `parse(print(spec))` gives the same IR (up to locations).

A `Layout` says how a whole spec is arranged: `COMPACT` (declarations, then the transitions) or
`SECTIONS` (blank lines between the parts, a column of trailing comments), and a spec may carry
comment lines (`Line`, `remarks`) that the IR itself does not keep.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from cra_lang.lang import ir
from cra_lang.lang.diagnostics import UNKNOWN, Location


@dataclass(frozen=True)
class Verbatim:
    """A guard or reward term that is already `.cra` text, printed as it is.

    The rules of a derived `Machine` (emulating RM, trap state) keep only the text of their
    guards and rewards (`Rule.guard`, `Reward.text`, both printed by this module or built from
    proposition names), so `emit/spec` passes that text through in place of a tree.
    """

    text: str
    loc: Location = UNKNOWN


_ATOM = re.compile(r"[A-Za-z0-9_.]+(\[[0-9]+\])?")


def _verbatim(v: Verbatim, parent: int) -> str:
    atomic = _ATOM.fullmatch(v.text) is not None
    return v.text if parent == 0 or atomic else f"({v.text})"


# ---------------------------------------------------------------------------- guards and terms
#
# The printers fold the tree bottom-up (`ir.fold`, no recursion, so a guard 10,000 deep
# prints): each node becomes its text and its precedence, and a parent wraps a child in
# parentheses when the child binds more loosely than the parent needs.

_G_PREC = {ir.GOr: 1, ir.GAnd: 2, ir.GNot: 3}
_TIGHT = 100  # the precedence of text that never needs parentheses
Part = tuple[str, int]  # (text, precedence)


def _wrap(part: Part, need: int) -> str:
    text, prec = part
    return f"({text})" if prec < need else text


def _verbatim_part(v: Verbatim) -> Part:
    """Atomic text never needs parentheses; any other is wrapped inside an operator."""
    return v.text, (_TIGHT if _ATOM.fullmatch(v.text) else 0)


def _guard_part(g: ir.Guard | Verbatim, parts: list[Part], grouped: bool) -> Part:
    if isinstance(g, Verbatim):
        return _verbatim_part(g)
    if isinstance(g, ir.GConst):
        return ("true" if g.value else "false"), _TIGHT
    if isinstance(g, ir.GProp):
        return g.name, _TIGHT
    if isinstance(g, ir.GZero):
        return f"{g.counter} {'==' if g.is_zero else '!='} 0", _TIGHT
    prec = _G_PREC[type(g)]
    if isinstance(g, ir.GNot):
        return "not " + _wrap(parts[0], prec), prec
    if isinstance(g, ir.GAnd):
        return " and ".join(_wrap(p, prec) for p in parts), prec
    # `and` binds tighter than `or`: its operands need parentheses here only when grouped
    inner = _G_PREC[ir.GNot] if grouped else prec
    return " or ".join(_wrap(p, inner) for p in parts), prec


def format_guard(g: ir.Guard | Verbatim | None, parent: int = 0, *,
                 grouped: bool = False) -> str:
    """A guard with the fewest parentheses precedence allows.

    `grouped` also parenthesises a conjunction of several literals inside a disjunction
    (`(a and b) or c`), which `cra import-rm` uses for readability.
    """
    if g is None:
        return "otherwise"
    part = ir.fold(g, ir.children, lambda n, ps: _guard_part(n, ps, grouped))
    return _wrap(part, parent)


_T_PREC = {"+": 1, "-": 1, "*": 2, "/": 2, "neg": 3, "^": 4}


def format_number(v: float) -> str:
    """`3` for integral values below 10^15, else Python's shortest round-tripping `repr`."""
    return str(int(v)) if float(v).is_integer() and abs(v) < 1e15 else repr(float(v))


def _term_part(t: ir.Term | Verbatim, parts: list[Part]) -> Part:
    if isinstance(t, Verbatim):
        return _verbatim_part(t)
    if isinstance(t, ir.TNum):
        return format_number(t.value), _TIGHT
    if isinstance(t, ir.TFeature):
        return (t.name if t.index is None else f"{t.name}[{t.index}]"), _TIGHT
    if isinstance(t, ir.TCall):
        return f"{t.func}({', '.join(p[0] for p in parts)})", _TIGHT
    if isinstance(t, ir.TUnary):
        prec = _T_PREC["neg"]
        return "-" + _wrap(parts[0], prec), prec
    if isinstance(t, ir.TNary):  # left-associative: later operands bind one level tighter
        prec = _T_PREC[t.ops[0]]
        pieces = [_wrap(parts[0], prec)]
        pieces += [f"{op} {_wrap(p, prec + 1)}" for op, p in zip(t.ops, parts[1:], strict=True)]
        return " ".join(pieces), prec
    prec = _T_PREC[t.op]
    if t.op == "^":  # right-associative
        return f"{_wrap(parts[0], prec + 1)} ^ {_wrap(parts[1], prec)}", prec
    return f"{_wrap(parts[0], prec)} {t.op} {_wrap(parts[1], prec + 1)}", prec


def format_term(t: ir.Term | Verbatim, parent: int = 0) -> str:
    """A reward term with the fewest parentheses precedence and associativity allow."""
    return _wrap(ir.fold(t, ir.children, _term_part), parent)


# ---------------------------------------------------------------------------- transitions


def _int_text(v: int | ir.ParamRef) -> str:
    """An integer as written: a parameter reference (unresolved IR) prints as its name."""
    if isinstance(v, ir.ParamRef):
        return f"-{v.name}" if v.negate else v.name
    return str(v)


def _update_op(v: int | ir.ParamRef) -> str:
    negative = v.negate if isinstance(v, ir.ParamRef) else v < 0
    return "-=" if negative else "+="


def _magnitude(v: int | ir.ParamRef) -> str:
    return v.name if isinstance(v, ir.ParamRef) else str(abs(v))


def format_updates(updates: Sequence[ir.Update]) -> str:
    """`n += 1, m -= 2`."""
    return ", ".join(f"{u.counter} {_update_op(u.amount)} {_magnitude(u.amount)}"
                     for u in updates)


def transition_head(t: ir.Transition, width: int = 0) -> str:
    """`u -> v`, the source padded to `width`."""
    return f"{t.source.ljust(width)} -> {t.target}"


def transition_body(t: ir.Transition, grouped: bool = False) -> str:
    """`on GUARD do UPDATES reward TERM` (or `otherwise ...`), the parts after the head."""
    parts = ["otherwise" if t.guard is None else "on " + format_guard(t.guard, grouped=grouped)]
    if t.updates:
        parts.append("do " + format_updates(t.updates))
    if t.reward is not None:
        parts.append("reward " + format_term(t.reward))
    return " ".join(parts)


def format_transition(t: ir.Transition, width: int = 0) -> str:
    """One transition line, its head padded to `width` so that the triggers line up."""
    return f"{transition_head(t).ljust(width)} {transition_body(t)}"


# ---------------------------------------------------------------------------- whole specs


@dataclass(frozen=True)
class Line:
    """One line of the transition part: a transition with a trailing comment, or a comment.

    `transition=None` makes a comment line; `comment` is the text after `# ` (may be empty).
    """

    transition: ir.Transition | None
    comment: str = ""


@dataclass(frozen=True)
class Layout:
    """How `format_spec` arranges a spec.

    `sections`: blank lines between the header, the name, the alphabet, the states and the
    transitions; `start_first`: `start` right after `states` rather than after `reject`;
    `align`: "none" (one space after the head), "head" (heads padded to one width) or
    "columns" (heads and bodies padded, so trailing comments form a column); `grouped`: see
    `format_guard`; `pad_source`: sources padded to one width too, so that the arrows line up
    (`cra fmt`).
    """

    sections: bool = False
    start_first: bool = False
    align: Literal["none", "head", "columns"] = "head"
    grouped: bool = False
    pad_source: bool = False


COMPACT = Layout()
"""Declarations, then one transition per line with the heads lined up."""

SECTIONS = Layout(sections=True, start_first=True, align="columns", grouped=True)
"""The layout of `cra import-rm`: parts separated by blank lines, comments in a column."""


def _name_lines(spec: ir.Spec) -> list[str]:
    # a composition's imports and `machine NAME = EXPR` (docs/language.md "Composition")
    out = [f'import "{i.path}" as {i.alias}' for i in spec.imports]
    if spec.composition is not None:
        out.append(f"machine {spec.composition.name} = "
                   f"{format_composition(spec.composition.expr)}")
    elif spec.name:
        out.append(f"machine {spec.name}")
    for p in spec.params:
        rng = f" in {p.low}..{p.high}" if p.low is not None else ""
        out.append(f"param {p.name} = {p.value}{rng}")
    if spec.horizon is not None:
        out.append(f"horizon {_int_text(spec.horizon)}")
    if spec.continuing is not None:
        c = spec.continuing.threshold
        out.append("continuing" if c is None else "continuing success >= " + (
            c.name if isinstance(c, ir.ParamRef) else format_number(c)))
    return out


def _alphabet_lines(spec: ir.Spec) -> list[str]:
    out = []
    if spec.propositions:
        props = ", ".join(p.name for p in spec.propositions)
        out.append(f"propositions {props}{' exclusive' if spec.exclusive else ''}")
    if spec.counters:
        cs = ", ".join(c.name if c.initial == 0 else f"{c.name} = {_int_text(c.initial)}"
                       for c in spec.counters)
        out.append(f"counters {cs}")
    if spec.features:
        fs = [f"{f.name}{'' if f.dim is None else f'[{f.dim}]'} in "
              f"[{format_number(f.low)}, {format_number(f.high)}]" for f in spec.features]
        out.append("features " + ", ".join(fs))
    return out


def _pattern_lines(spec: ir.Spec) -> list[str]:
    """Unexpanded `pattern` statements (parse(..., expand_patterns=False)), as written."""
    out = []
    for p in spec.patterns:
        line = f"pattern {p.body.strip()}"
        if p.ignore:
            line += " ignore " + ", ".join(i.name for i in p.ignore)
        if p.reward is not None:
            line += f" reward {format_term(p.reward)}"
        out.append(line)
    return out


def format_ltlf(decl: ir.LtlfDecl) -> str:
    """`ltlf goal "FORMULA" [reward TERM]`, the formula as written."""
    line = f'ltlf {decl.reading} "{decl.formula}"'
    return line + (f" reward {format_term(decl.reward)}" if decl.reward is not None else "")


def _ltlf_lines(spec: ir.Spec) -> list[str]:
    """Unexpanded `ltlf` statements (parse(..., expand_patterns=False)), as written."""
    return [format_ltlf(d) for d in spec.ltlf]


def _state_lines(spec: ir.Spec, start_first: bool) -> list[str]:
    groups = {}
    for kind, kw in (("normal", "states"), ("accept", "accept"), ("reject", "reject")):
        names = [s.name for s in spec.states if s.kind == kind]
        groups[kw] = f"{kw} {', '.join(names)}" if names else None
    groups["start"] = f"start {spec.start}" if spec.start else None
    order = (("states", "start", "accept", "reject") if start_first
             else ("states", "accept", "reject", "start"))
    return [groups[k] for k in order if groups[k] is not None]


def _transition_lines(lines: Sequence[Line], layout: Layout) -> list[str]:
    width_s = max((len(ln.transition.source) for ln in lines if ln.transition is not None),
                  default=0) if layout.pad_source else 0
    rows = [(transition_head(ln.transition, width_s),
             transition_body(ln.transition, layout.grouped))
            if ln.transition is not None else None for ln in lines]
    width_h = max((len(r[0]) for r in rows if r), default=0) if layout.align != "none" else 0
    width_b = max((len(r[1]) for r in rows if r), default=0) if layout.align == "columns" else 0
    out = []
    for ln, row in zip(lines, rows, strict=True):
        if row is None:
            out.append(f"# {ln.comment}".rstrip())
            continue
        text = f"{row[0].ljust(width_h)} {row[1].ljust(width_b)}"
        out.append(f"{text}  # {ln.comment}".rstrip() if ln.comment else text.rstrip())
    return out


_C_PREC = {"or": 1, "and": 2, "then": 3}


def format_composition(expr: ir.ComposeExpr) -> str:
    """A composition expression with the parentheses precedence needs (`then` > `and` >
    `or`)."""

    def combine(n: ir.ComposeExpr, args: list[Part]) -> Part:
        if isinstance(n, ir.CRef):
            return n.alias, _TIGHT
        if isinstance(n, ir.LtlfDecl):  # parenthesised inside an operator when it has a reward
            return format_ltlf(n), (_TIGHT if n.reward is None else 0)
        prec = _C_PREC[n.op]
        return f" {n.op} ".join(_wrap(a, prec + 1) for a in args), prec

    return ir.fold(expr, ir.compose_children, combine)[0]


def format_spec(spec: ir.Spec, header: str | None = None, *, layout: Layout = COMPACT,
                lines: Sequence[Line] | None = None, remarks: Sequence[str] = ()) -> str:
    """The spec as `.cra` text, declarations in canonical order.

    `header` becomes leading `#` lines, `remarks` `#` lines after the state declarations, and
    `lines` (default: the spec's transitions, without comments) the transition part.
    """
    head = [f"# {line}".rstrip() for line in header.splitlines()] if header else []
    states = (_pattern_lines(spec) + _ltlf_lines(spec) + _state_lines(spec, layout.start_first)
              + [f"# {r}".rstrip() for r in remarks])
    if lines is None:
        lines = [Line(t) for t in spec.transitions]
    body = _transition_lines(lines, layout)
    if layout.sections:
        parts = [head, _name_lines(spec), _alphabet_lines(spec), states, body]
        return "\n\n".join("\n".join(p) for p in parts if p) + "\n"
    decls = head + _name_lines(spec) + _alphabet_lines(spec) + states
    return "\n".join([*decls, "", *body]) + "\n"
