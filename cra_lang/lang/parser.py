"""Text -> IR: the Lark grammar `grammars/cra.lark` and a Transformer into `cra_lang.lang.ir`.

The grammar is LALR(1) with `strict=True` (no silent terminal collisions) and
`propagate_positions=True` (every node knows its span).  Syntax errors become diagnostics that
say, in words, what was expected; user text is never evaluated or pattern-matched outside the
grammar.
"""

from __future__ import annotations

import functools
from importlib import resources
from pathlib import Path

from lark import Lark, Token, Tree, v_args
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken
from lark.visitors import Transformer_NonRecursive

from cra_lang.lang import ir
from cra_lang.lang.diagnostics import CraError, Diagnostic, Location

_HUMAN = {
    "NAME": "a name",
    "INT": "a non-negative integer",
    "SIGNED_INT": "an integer",
    "NUMBER": "a number",
    "SIGNED_NUMBER": "a number",
    "ADD_OP": "'+=' or '-='",
    "CMP_OP": "'==' or '!='",
    "EXCLUSIVE": "'exclusive'",
    "OTHERWISE": "'otherwise'",
    "$END": "end of file",
}


def grammar_text(name: str = "cra.lark") -> str:
    """The grammar shipped as package data (the top-level `grammars/` folder)."""
    return resources.files("cra_lang.grammars").joinpath(name).read_text(encoding="utf-8")


def _cache_file(name: str, text: str) -> str | bool:
    """Building the LALR tables costs ~0.2 s; Lark can pickle them.  Keyed by grammar hash."""
    import hashlib
    import os
    import tempfile

    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    for root in (os.path.join(base, "cra-lang"), os.path.join(tempfile.gettempdir(), "cra-lang")):
        try:
            os.makedirs(root, exist_ok=True)
            if os.access(root, os.W_OK):
                return os.path.join(root, f"{name}.{digest}.lark-cache")
        except OSError:
            continue
    return False


@functools.cache
def lark_parser(name: str = "cra.lark") -> Lark:
    text = grammar_text(name)
    return Lark(
        text,
        parser="lalr",
        strict=True,
        propagate_positions=True,
        maybe_placeholders=False,
        cache=_cache_file(name, text),
    )


def _describe_terminal(parser: Lark, name: str) -> str:
    if name in _HUMAN:
        return _HUMAN[name]
    for term in parser.terminals:
        if term.name == name:
            pat = term.pattern
            if pat.type == "str":
                return f"'{pat.value}'"
            return name.lower()
    return name.lower()


def describe_expected(parser: Lark, names: set[str] | frozenset[str]) -> str:
    words = sorted({_describe_terminal(parser, n) for n in names})
    if not words:
        return "nothing"
    if len(words) == 1:
        return words[0]
    if len(words) > 8:
        return ", ".join(words[:8]) + ", ..."
    return ", ".join(words[:-1]) + " or " + words[-1]


def syntax_diagnostic(err: UnexpectedInput, file: str, parser: Lark) -> Diagnostic:
    """Turn a Lark exception into one human diagnostic."""
    if isinstance(err, UnexpectedToken):
        tok = err.token
        if tok.type == "$END":
            found = "end of file"
            line = getattr(err, "line", None) or 1
            col = getattr(err, "column", None) or 1
        else:
            found = f"'{tok.value}'"
            line, col = tok.line or 1, tok.column or 1
        expected = describe_expected(parser, err.expected)
        end_col = (col + len(str(tok.value))) if tok.type != "$END" else col + 1
        loc = Location(file, line, col, line, end_col)
        return Diagnostic("error", f"syntax error: unexpected {found}; expected {expected}", loc,
                          code="syntax")
    if isinstance(err, UnexpectedCharacters):
        loc = Location(file, err.line, err.column, err.line, err.column + 1)
        ch = err.char
        return Diagnostic("error", f"syntax error: unexpected character {ch!r}", loc,
                          code="syntax")
    if isinstance(err, UnexpectedEOF):
        expected = describe_expected(parser, set(err.expected))
        loc = Location(file, getattr(err, "line", 1) or 1, getattr(err, "column", 1) or 1)
        return Diagnostic("error", f"syntax error: unexpected end of file; expected {expected}",
                          loc, code="syntax")
    loc = Location(file, getattr(err, "line", 1) or 1, getattr(err, "column", 1) or 1)
    return Diagnostic("error", f"syntax error: {err}", loc, code="syntax")


MAX_DIGITS = 40
"""Longer integer literals are refused before conversion (Python refuses > 4,300 digits, and
nothing the machine stores needs more than 19)."""


def _int(file: str, tok: Token) -> int:
    """An integer literal, or a located error for one with absurdly many digits."""
    if len(tok.value.lstrip("+-")) > MAX_DIGITS:
        raise _GrammarLevelError(Diagnostic(
            "error", f"number out of range: an integer literal of {len(tok.value)} digits "
            f"(at most {MAX_DIGITS})", _tok_loc(file, tok), code="number-range"))
    return int(tok.value)


def _tok_loc(file: str, tok: Token) -> Location:
    return Location(file, tok.line or 1, tok.column or 1, tok.end_line, tok.end_column)


class _ToIR(Transformer_NonRecursive):
    """Parse tree -> IR nodes.  Declarations are collected and assembled into one `ir.Spec`.

    Non-recursive (Lark's postfix transformer): a guard of 10,000 nested `not`s is transformed
    in a loop, not in 10,000 Python frames.
    """

    def __init__(self, file: str):
        super().__init__()
        self.file = file

    def _loc(self, meta) -> Location:
        if getattr(meta, "empty", True):
            return Location(self.file, 1, 1)
        return Location(self.file, meta.line, meta.column, meta.end_line, meta.end_column)

    # -- declarations: each returns a tagged tuple that `start` assembles
    @v_args(meta=True)
    def machine_decl(self, meta, c):
        return ("setting", ir.Setting("machine", str(c[0]), self._loc(meta)))

    @v_args(meta=True)
    def horizon_decl(self, meta, c):
        _int(self.file, c[0])
        return ("setting", ir.Setting("horizon", str(c[0]), self._loc(meta)))

    @v_args(meta=True)
    def start_decl(self, meta, c):
        return ("setting", ir.Setting("start", str(c[0]), self._loc(meta)))

    @v_args(meta=True)
    def propositions_decl(self, meta, c):
        exclusive = any(isinstance(t, Token) and t.type == "EXCLUSIVE" for t in c)
        props = [ir.PropositionDecl(str(t), _tok_loc(self.file, t))
                 for t in c if isinstance(t, Token) and t.type == "NAME"]
        return ("propositions", props, exclusive, self._loc(meta))

    def counters_decl(self, c):
        return ("counters", list(c))

    def counter_decl(self, c):
        name = c[0]
        initial = _int(self.file, c[1]) if len(c) > 1 else 0
        return ir.CounterDecl(str(name), initial, _tok_loc(self.file, name))

    def features_decl(self, c):
        return ("features", list(c))

    def feature_decl(self, c):
        name = c[0]
        if len(c) == 4:
            dim, low, high = _int(self.file, c[1]), c[2], c[3]
        else:
            dim, low, high = None, c[1], c[2]
        return ir.FeatureDecl(str(name), dim, low, high, _tok_loc(self.file, name))

    def signed_number(self, c):
        return float(c[0])

    def _states(self, c, kind):
        return ("states", [ir.StateDecl(str(t), kind, _tok_loc(self.file, t)) for t in c])

    def states_decl(self, c):
        return self._states(c, "normal")

    def accept_decl(self, c):
        return self._states(c, "accept")

    def reject_decl(self, c):
        return self._states(c, "reject")

    # -- transitions
    @v_args(meta=True)
    def transition(self, meta, c):
        src, dst, trigger = c[0], c[1], c[2]
        guard = None if isinstance(trigger, Token) and trigger.type == "OTHERWISE" else trigger
        updates: tuple[ir.Update, ...] = ()
        reward = None
        for item in c[3:]:
            if isinstance(item, tuple) and item and item[0] == "update":
                updates = item[1]
            elif isinstance(item, tuple) and item and item[0] == "reward":
                reward = item[1]
        return ("transition", ir.Transition(
            str(src), str(dst), guard, updates, reward, self._loc(meta),
            _tok_loc(self.file, src), _tok_loc(self.file, dst)))

    def update(self, c):
        return ("update", tuple(c))

    @v_args(meta=True)
    def assignment(self, meta, c):
        amount = _int(self.file, c[2])
        if str(c[1]) == "-=":
            amount = -amount
        return ir.Update(str(c[0]), amount, self._loc(meta))

    def reward(self, c):
        return ("reward", c[0])

    # -- guards
    @v_args(meta=True)
    def g_or(self, meta, c):
        args: list[ir.Guard] = []
        for a in c:
            args.extend(a.args if isinstance(a, ir.GOr) else (a,))
        return ir.GOr(tuple(args), self._loc(meta))

    @v_args(meta=True)
    def g_and(self, meta, c):
        args: list[ir.Guard] = []
        for a in c:
            args.extend(a.args if isinstance(a, ir.GAnd) else (a,))
        return ir.GAnd(tuple(args), self._loc(meta))

    @v_args(meta=True)
    def g_not(self, meta, c):
        return ir.GNot(c[0], self._loc(meta))

    @v_args(meta=True)
    def g_true(self, meta, c):
        return ir.GConst(True, self._loc(meta))

    @v_args(meta=True)
    def g_false(self, meta, c):
        return ir.GConst(False, self._loc(meta))

    def g_prop(self, c):
        return ir.GProp(str(c[0]), _tok_loc(self.file, c[0]))

    @v_args(meta=True)
    def g_test(self, meta, c):
        name, op, value = c
        loc = self._loc(meta)
        if _int(self.file, value) != 0:
            # Counter machines only test for zero (Section 2.3.4); say so precisely.
            raise _GrammarLevelError(Diagnostic(
                "error",
                f"counters can only be tested against 0 (zero test), not {value}: "
                f"write '{name} == 0' or '{name} != 0'",
                _tok_loc(self.file, value), code="zero-test"))
        return ir.GZero(str(name), str(op) == "==", loc)

    # -- terms
    @v_args(meta=True)
    def t_num(self, meta, c):
        return ir.TNum(float(c[0]), self._loc(meta))

    def t_feature(self, c):
        return ir.TFeature(str(c[0]), None, _tok_loc(self.file, c[0]))

    @v_args(meta=True)
    def t_component(self, meta, c):
        return ir.TFeature(str(c[0]), _int(self.file, c[1]), self._loc(meta))

    @v_args(meta=True)
    def t_call(self, meta, c):
        return ir.TCall(str(c[0]), tuple(c[1:]), self._loc(meta))

    @v_args(meta=True)
    def t_neg(self, meta, c):
        return ir.TUnary("neg", c[0], self._loc(meta))

    @v_args(meta=True)
    def t_pow(self, meta, c):
        return ir.TBinary("^", c[0], c[1], self._loc(meta))

    def sum_op(self, c):
        return str(c[0])

    product_op = sum_op

    @v_args(meta=True)
    def t_sum(self, meta, c):
        return self._chain(meta, c)

    t_product = t_sum

    def _chain(self, meta, c) -> ir.TNary:
        """`a op b op c ...` as one flat node; a parenthesised chain of the same level on the
        left (`(a - b) - c`) is spliced in, which keeps the left-to-right meaning."""
        args: list[ir.Term] = list(c[0::2])
        ops: list[str] = list(c[1::2])
        first = args[0]
        if isinstance(first, ir.TNary) and (first.ops[0] in "+-") == (ops[0] in "+-"):
            args[:1] = first.args
            ops[:0] = first.ops
        return ir.TNary(tuple(ops), tuple(args), self._loc(meta))  # type: ignore[arg-type]

    # -- the whole file
    def start(self, items):
        settings: list[ir.Setting] = []
        props: list[ir.PropositionDecl] = []
        counters: list[ir.CounterDecl] = []
        features: list[ir.FeatureDecl] = []
        states: list[ir.StateDecl] = []
        transitions: list[ir.Transition] = []
        exclusive = False
        for item in items:
            tag = item[0]
            if tag == "setting":
                settings.append(item[1])
            elif tag == "propositions":
                props.extend(item[1])
                exclusive = exclusive or item[2]
            elif tag == "counters":
                counters.extend(item[1])
            elif tag == "features":
                features.extend(item[1])
            elif tag == "states":
                states.extend(item[1])
            elif tag == "transition":
                transitions.append(item[1])

        def first(key: str) -> ir.Setting | None:
            return next((s for s in settings if s.key == key), None)

        name = first("machine")
        horizon = first("horizon")
        start = first("start")
        return ir.Spec(
            file=self.file,
            name=name.value if name else None,
            horizon=int(horizon.value) if horizon else None,
            start=start.value if start else None,
            exclusive=exclusive,
            propositions=tuple(props),
            counters=tuple(counters),
            features=tuple(features),
            states=tuple(states),
            transitions=tuple(transitions),
            settings=tuple(settings),
            loc=Location(self.file, 1, 1),
        )


class _GrammarLevelError(Exception):
    def __init__(self, diagnostic: Diagnostic):
        super().__init__(diagnostic.message)
        self.diagnostic = diagnostic


MAX_NESTING = 10_000
"""Deepest guard or term accepted.  Every walker is iterative, so this is not a Python limit: it
bounds the work and the size of the printed form (and what little stays recursive, `repr`)."""

BOM = "\ufeff"


def parse(text: str, file: str = "<string>") -> ir.Spec:
    """Parse spec text into the IR; raises `CraError` with file:line:col diagnostics."""
    if text.startswith(BOM):  # editors on Windows write one; it is not part of the text
        text = text[len(BOM):]
    parser = lark_parser()
    try:
        tree: Tree = parser.parse(text)
    except UnexpectedInput as err:
        raise CraError([syntax_diagnostic(err, file, parser)], {file: text}) from None
    try:
        spec = _ToIR(file).transform(tree)
    except Exception as err:  # lark wraps transformer errors in VisitError
        inner = getattr(err, "orig_exc", err)
        if isinstance(inner, _GrammarLevelError):
            raise CraError([inner.diagnostic], {file: text}) from None
        raise
    too_deep = _too_deep(spec)
    if too_deep:
        raise CraError(too_deep, {file: text})
    return spec


def _too_deep(spec: ir.Spec) -> list[Diagnostic]:
    """One located error per guard or reward nested deeper than `MAX_NESTING`."""
    out = []
    for t in spec.transitions:
        for root in (t.guard, t.reward):
            if root is not None and ir.depth(root) > MAX_NESTING:
                out.append(Diagnostic("error", f"nesting too deep (limit {MAX_NESTING})",
                                      root.loc, code="too-deep"))
    return out


def parse_file(path: str | Path) -> tuple[ir.Spec, str]:
    """Read and parse a file; returns the IR and the text (kept for rendering diagnostics)."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as err:
        raise CraError([Diagnostic("error", f"cannot read spec: {err.strerror}",
                                   Location(str(path), 1, 1), code="io")]) from None
    except UnicodeDecodeError:
        raise CraError([Diagnostic("error", "spec is not valid UTF-8 text",
                                   Location(str(path), 1, 1), code="io")]) from None
    return parse(text, str(path)), text
