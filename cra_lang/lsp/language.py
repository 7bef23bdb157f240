"""What the editor server knows about a spec, without any protocol: diagnostics, the declared
names, hover text, definitions and completions.

Positions here are 1-based lines and columns in code points, as in `Location`; the server
converts them to the protocol's units.  Everything comes from the language core: the parser,
`check` (so diagnostics are exactly those of `cra check`), the printer (the rules shown on a
state's hover) and the grammar itself (the keywords).
"""

from __future__ import annotations

import functools
import itertools
import re
from dataclasses import dataclass
from typing import Literal

from cra_lang.lang import ir
from cra_lang.lang.check import check
from cra_lang.lang.compose import compose, is_composition, product_warnings
from cra_lang.lang.diagnostics import CraError, Diagnostic, Location
from cra_lang.lang.ltlf import OPERATORS
from cra_lang.lang.parser import lark_parser, parse
from cra_lang.lang.printer import format_number, transition_body, transition_head
from cra_lang.lang.terms import FUNCTIONS

Kind = Literal["proposition", "counter", "feature", "state", "keyword", "function"]

WORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
TOKEN = re.compile(r"->|\+=|-=|==|!=|[A-Za-z_][A-Za-z0-9_]*|[0-9][0-9.eE+-]*|\S")
MAX_RULES_SHOWN = 40


@functools.cache
def keywords() -> tuple[str, ...]:
    """The grammar's keywords (its word-shaped literal terminals), sorted."""
    return tuple(sorted(t.pattern.value for t in lark_parser().terminals
                        if t.pattern.type == "str" and WORD.fullmatch(t.pattern.value)))


def diagnostics(text: str, file: str) -> tuple[ir.Spec | None, list[Diagnostic]]:
    """The spec (None on a syntax error) and the diagnostics `cra check` reports for it."""
    try:
        spec = parse(text, file)
    except CraError as err:
        return None, list(err.diagnostics)
    if is_composition(spec):
        return spec, _composition_diagnostics(spec, text, file)
    return spec, check(spec)


def _composition_diagnostics(spec: ir.Spec, text: str, file: str) -> list[Diagnostic]:
    """What `cra check` reports for a composition (its product), each diagnostic located in
    this document: one in an imported file is shown at the import that brought it in."""
    try:
        composed = compose(spec, text)
    except CraError as err:
        diags = list(err.diagnostics)
    else:
        found = check(composed.spec)
        diags = ([d for d in found if d.severity == "error"] + product_warnings(found)
                 + composed.warnings)
    out = []
    for d in diags:
        if d.location.file != file:
            here = next((loc for _, loc in d.notes if loc is not None and loc.file == file),
                        None)
            if here is None:
                continue
            d = Diagnostic(d.severity, f"{d.location}: {d.message}", here, d.notes, d.code)
        out.append(d)
    return out


# ---------------------------------------------------------------------------- names


@dataclass(frozen=True)
class Symbol:
    """A declared name: what it is, where it is declared and a one-line description."""

    name: str
    kind: Kind
    loc: Location
    detail: str


def _state_detail(spec: ir.Spec, s: ir.StateDecl) -> str:
    kind = {"normal": "state", "accept": "accepting state", "reject": "rejecting state"}[s.kind]
    return f"start {kind}" if s.name == spec.start else kind


def symbols(spec: ir.Spec) -> dict[str, Symbol]:
    """Every declared name (the first declaration of a name wins, as in `check`)."""
    out: dict[str, Symbol] = {}
    excl = " (exclusive)" if spec.exclusive else ""
    for p in spec.propositions:
        out.setdefault(p.name, Symbol(p.name, "proposition", p.loc, f"proposition{excl}"))
    for c in spec.counters:
        out.setdefault(c.name, Symbol(c.name, "counter", c.loc, f"counter, starts at {c.initial}"))
    for f in spec.features:
        shape = "" if f.dim is None else f"[{f.dim}]"
        out.setdefault(f.name, Symbol(
            f.name, "feature", f.loc,
            f"feature{shape} in [{format_number(f.low)}, {format_number(f.high)}]"))
    for s in spec.states:
        out.setdefault(s.name, Symbol(s.name, "state", s.loc, _state_detail(spec, s)))
    return out


_DECLARES: dict[str, Kind] = {"propositions": "proposition", "counters": "counter",
                              "features": "feature", "states": "state", "accept": "state",
                              "reject": "state"}


def scan_symbols(text: str) -> dict[str, Symbol]:
    """The names declared on declaration lines, found without parsing: what completion offers
    for a document that has never parsed (a name right after the keyword or a comma)."""
    out: dict[str, Symbol] = {}
    for i, line in enumerate(text.split("\n"), start=1):
        toks = list(TOKEN.finditer(line.split("#", 1)[0]))
        kind = _DECLARES.get(toks[0].group()) if toks else None
        if kind is None:
            continue
        for prev, tok in itertools.pairwise(toks):
            name = tok.group()
            if prev.group() in (toks[0].group(), ",") and WORD.fullmatch(name) \
                    and name not in keywords():
                loc = Location("", i, tok.start() + 1, i, tok.end() + 1)
                out.setdefault(name, Symbol(name, kind, loc, kind))
    return out


def word_at(text: str, line: int, column: int) -> tuple[str, Location] | None:
    """The name under (or just before) a position, outside comments, and its span."""
    lines = text.split("\n")
    if not 1 <= line <= len(lines):
        return None
    src = lines[line - 1]
    hash_at = src.find("#")
    for m in WORD.finditer(src):
        if m.start() <= column - 1 <= m.end() and (hash_at < 0 or m.start() < hash_at):
            return m.group(), Location("", line, m.start() + 1, line, m.end() + 1)
    return None


def still_declared(text: str, sym: Symbol) -> bool:
    """Whether the declaration of `sym` (from an older parse) is still where it was."""
    found = word_at(text, sym.loc.line, sym.loc.column)
    return found is not None and found[0] == sym.name and found[1].column == sym.loc.column


# ---------------------------------------------------------------------------- hover


def _source_line(text: str, line: int) -> str:
    lines = text.split("\n")
    return lines[line - 1].strip() if 1 <= line <= len(lines) else ""


def _uses(spec: ir.Spec, counter: str) -> str:
    updated = sum(any(u.counter == counter for u in t.updates) for t in spec.transitions)
    tested = sum(any(isinstance(n, ir.GZero) and n.counter == counter for n in ir.walk(t.guard))
                 for t in spec.transitions if t.guard is not None)
    return f"updated by {updated} rule(s), tested by {tested}"


def _rules(spec: ir.Spec, state: str) -> list[str]:
    rules = [t for t in spec.transitions if t.source == state]
    width = max((len(transition_head(t)) for t in rules), default=0)
    shown = [f"{transition_head(t).ljust(width)} {transition_body(t, grouped=True)}"
             for t in rules[:MAX_RULES_SHOWN]]
    if len(rules) > MAX_RULES_SHOWN:
        shown.append(f"# ... and {len(rules) - MAX_RULES_SHOWN} more")
    return shown


def hover(spec: ir.Spec, text: str, name: str) -> str | None:
    """Markdown for a declared name: its declaration (and, for a state, its rules)."""
    sym = symbols(spec).get(name)
    if sym is None:
        if name in keywords():
            return f"`{name}`: keyword of the `.cra` language (docs/language.md)"
        if name in FUNCTIONS:
            return f"`{name}(...)`: reward-term function"
        return None
    out = [f"**{sym.kind}** `{name}`: {sym.detail}", "",
           f"declared on line {sym.loc.line}:", "```cra", _source_line(text, sym.loc.line), "```"]
    if sym.kind == "counter":
        out.insert(1, _uses(spec, name))
    if sym.kind == "state":
        rules = _rules(spec, name)
        out += ["", f"rules ({len([t for t in spec.transitions if t.source == name])}):"]
        out += ["```cra", *rules, "```"] if rules else ["none (a terminal state absorbs)"]
    return "\n".join(out)


# ---------------------------------------------------------------------------- completion


@dataclass(frozen=True)
class Completion:
    label: str
    kind: Kind
    detail: str


_STATEMENT = ("machine", "horizon", "propositions", "counters", "features", "states", "start",
              "accept", "reject")
_DECLARING = {"machine", "horizon", "propositions", "counters", "features", "states", "accept",
              "reject"}
_GUARD_OPEN = {"on", "and", "or", "not", "("}
_IN_FORMULA = re.compile(r'\bltlf\s+(?:goal\s+|constraint\s+)?"[^"]*$')


def _of(syms: dict[str, Symbol], *kinds: Kind) -> list[Completion]:
    return [Completion(s.name, s.kind, s.detail) for s in syms.values() if s.kind in kinds]


def _kw(*words: str) -> list[Completion]:
    return [Completion(w, "keyword", "keyword") for w in words if w in keywords()]


def _in_guard(last: str, syms: dict[str, Symbol]) -> list[Completion]:
    if last in _GUARD_OPEN:
        return _of(syms, "proposition", "counter") + _kw("not", "true", "false")
    return _kw("and", "or", "do", "reward")


def completions(text: str, line: int, column: int,
                syms: dict[str, Symbol]) -> list[Completion]:
    """What may be typed at a position: names of the right kind and keywords, chosen from the
    statement so far on that line (anything, when the context says nothing)."""
    lines = text.split("\n")
    prefix = lines[line - 1][:column - 1] if 1 <= line <= len(lines) else ""
    if "#" in prefix:
        return []
    if _IN_FORMULA.search(prefix):  # inside the quotes of an `ltlf` formula
        return _of(syms, "proposition") + [Completion(w, "keyword", "LTLf operator")
                                             for w in OPERATORS]
    toks = TOKEN.findall(prefix)
    if toks and WORD.fullmatch(toks[-1]) and not prefix[-1:].isspace():
        toks = toks[:-1]  # the word being typed
    if not toks:
        return _kw(*_STATEMENT) + _of(syms, "state") + [
            Completion(k, "keyword", "keyword") for k in keywords() if k not in _STATEMENT]
    last = toks[-1]
    if last == "ltlf":
        return _kw("goal", "constraint")
    context = next((t for t in reversed(toks) if t in keywords() or t == "->"), None)
    if last == "->" or context == "start":
        return _of(syms, "state")
    if context in _DECLARING:
        return _kw("exclusive") if context == "propositions" and last != "," else []
    if context in ("on", "and", "or", "not"):
        return _in_guard(last, syms)
    if context == "do":
        return _of(syms, "counter") if last in ("do", ",") else _kw("reward")
    if context == "reward":
        funcs = [Completion(f, "function", "reward-term function") for f in FUNCTIONS]
        return _of(syms, "feature") + funcs
    if context == "->" and last not in keywords():
        return _kw("on", "otherwise")
    if context == "otherwise":
        return _kw("do", "reward")
    return [*_of(syms, "proposition", "counter", "feature", "state"),
            *(Completion(k, "keyword", "keyword") for k in keywords())]
