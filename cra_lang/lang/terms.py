"""Reward terms: type and bound checking, and compilation from IR to numpy trees
(`cra_lang.lang.rewards`).

Bounds use interval arithmetic over the declared feature ranges.  They are sound (every value
the term can take lies inside) but not always tight; Definition 5 only needs a lower bound that
is attained or under-estimated consistently, and the checks need to know a term is bounded.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from typing import TYPE_CHECKING

from cra_lang.lang import ir, rewards
from cra_lang.lang.diagnostics import Diagnostic, did_you_mean
from cra_lang.lang.lazy import lazy_import
from cra_lang.lang.printer import format_term

np = lazy_import("numpy", globals())  # `cra check` needs no numpy (lang/lazy.py)

if TYPE_CHECKING:
    import numpy as np

FUNCTIONS: dict[str, tuple[int, int]] = {  # name -> (min arity, max arity)
    "abs": (1, 1),
    "sqrt": (1, 1),
    "min": (2, 99),
    "max": (2, 99),
    "norm": (1, 1),
    "dist": (2, 2),
}


@dataclass(frozen=True)
class _Typed:
    node: rewards.Node
    dim: int | None  # None: scalar
    low: float  # per-component bounds
    high: float


class TermError(Exception):
    def __init__(self, diagnostic: Diagnostic):
        super().__init__(diagnostic.message)
        self.diagnostic = diagnostic


def _err(msg: str, loc, code: str = "reward-term") -> TermError:
    return TermError(Diagnostic("error", msg, loc, code=code))


def _mag(lo: float, hi: float) -> tuple[float, float]:
    """Bounds of |x| for x in [lo, hi]."""
    if lo <= 0 <= hi:
        return 0.0, max(-lo, hi)
    return min(abs(lo), abs(hi)), max(abs(lo), abs(hi))


def _mul(a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float]:
    prods = [x * y for x in a for y in b]
    return min(prods), max(prods)


def _pow(x: float, p: float) -> float:
    """`x ** p` on Python floats, with overflow as infinity (the caller rejects it)."""
    try:
        return float(x**p)
    except OverflowError:
        return math.inf


class _Compiler:
    """IR term -> typed numpy tree, bottom-up through `ir.fold` (no recursion, any depth)."""

    def __init__(self, features: dict[str, ir.FeatureDecl]):
        self.features = features

    def run(self, t: ir.Term) -> _Typed:
        if not ir.children(t):  # a number or a feature: no numpy operation runs
            return ir.fold(t, ir.children, self._node, self._enter)
        with np.errstate(all="ignore"):  # overflow is caught below, by the finite-bounds check
            return ir.fold(t, ir.children, self._node, self._enter)

    def _enter(self, t: ir.Term) -> None:
        """Checks that need no sub-terms, made before them so they are reported first."""
        if isinstance(t, ir.TCall):
            if t.func not in FUNCTIONS:
                raise _err(f"unknown function '{t.func}'{did_you_mean(t.func, FUNCTIONS)}; "
                           f"available: {', '.join(FUNCTIONS)}", t.loc, "unknown-function")
            lo_n, hi_n = FUNCTIONS[t.func]
            if not lo_n <= len(t.args) <= hi_n:
                want = str(lo_n) if lo_n == hi_n else f"at least {lo_n}"
                raise _err(f"'{t.func}' takes {want} argument(s), got {len(t.args)}", t.loc)

    def _node(self, t: ir.Term, kids: list[_Typed]) -> _Typed:
        typed = self._combine(t, kids)
        if isinstance(t, ir.TNum) and not math.isfinite(t.value):
            raise _err(f"number out of range: the largest finite number is "
                       f"{sys.float_info.max:.6g}", t.loc, "number-range")
        if not (math.isfinite(typed.low) and math.isfinite(typed.high)):
            raise _err(f"number out of range: the value of '{format_term(t)}' can exceed the "
                       f"largest finite float ({sys.float_info.max:.6g})", t.loc, "number-range")
        return typed

    def _combine(self, t: ir.Term, kids: list[_Typed]) -> _Typed:
        if isinstance(t, ir.TNum):
            return _Typed(rewards.Const(t.value), None, t.value, t.value)
        if isinstance(t, ir.TFeature):
            return self._feature(t)
        if isinstance(t, ir.TUnary):
            a = kids[0]
            if isinstance(a.node, rewards.Const):
                return _Typed(rewards.Const(-a.node.value), None, -a.high, -a.low)
            return _Typed(rewards.Op("neg", rewards.OPS["neg"], (a.node,), a.dim is not None),
                          a.dim, -a.high, -a.low)
        if isinstance(t, ir.TBinary):
            return self._binary(t.op, kids[0], kids[1], t.left, t.right, t.loc)
        if isinstance(t, ir.TNary):
            acc = kids[0]
            for i, (op, b) in enumerate(zip(t.ops, kids[1:], strict=True)):
                acc = self._binary(op, acc, b, t.args[i], t.args[i + 1], t.loc)
            return acc
        return self._call(t, kids)

    def _feature(self, t: ir.TFeature) -> _Typed:
        decl = self.features.get(t.name)
        if decl is None:
            raise _err(f"undeclared feature '{t.name}'{did_you_mean(t.name, self.features)}; "
                       f"declare it with 'features {t.name} in [LOW, HIGH]'", t.loc,
                       "unknown-feature")
        if t.index is not None:
            if decl.dim is None:
                raise _err(f"feature '{t.name}' is a scalar and cannot be indexed", t.loc)
            if t.index >= decl.dim:
                raise _err(f"index {t.index} out of range for feature '{t.name}' of dimension "
                           f"{decl.dim}", t.loc)
            return _Typed(rewards.Feat(t.name, t.index, False), None, decl.low, decl.high)
        return _Typed(rewards.Feat(t.name, None, decl.dim is not None), decl.dim,
                      decl.low, decl.high)

    def _same_dim(self, a: _Typed, b: _Typed, loc) -> int | None:
        if a.dim is not None and b.dim is not None and a.dim != b.dim:
            raise _err(f"vector dimensions differ ({a.dim} and {b.dim})", loc)
        return a.dim if a.dim is not None else b.dim

    def _binary(self, op: str, a: _Typed, b: _Typed, left: ir.Term, right: ir.Term,
                loc) -> _Typed:
        """`a op b` from typed operands; `left`/`right` are their IR, for messages."""
        dim = self._same_dim(a, b, loc)
        ia, ib = (a.low, a.high), (b.low, b.high)
        if op == "+":
            lo, hi = a.low + b.low, a.high + b.high
        elif op == "-":
            lo, hi = a.low - b.high, a.high - b.low
        elif op == "*":
            lo, hi = _mul(ia, ib)
        elif op == "/":
            if b.low <= 0 <= b.high:
                raise _err(f"unbounded operation: the divisor '{format_term(right)}' can be 0 "
                           f"(its range is [{b.low:g}, {b.high:g}])", right.loc, "unbounded")
            lo, hi = _mul(ia, (1 / b.high, 1 / b.low))
        else:  # ^
            if not isinstance(b.node, rewards.Const) or b.dim is not None:
                raise _err("the exponent of '^' must be a constant number", right.loc)
            p = b.node.value
            if a.dim is not None:
                raise _err("'^' applies to scalars only", loc)
            if not float(p).is_integer() and a.low < 0:
                raise _err(f"unbounded operation: '{format_term(left)}' can be negative, so "
                           f"a fractional power is undefined", left.loc, "unbounded")
            if p < 0 and a.low <= 0 <= a.high:
                raise _err(f"unbounded operation: '{format_term(left)}' can be 0, so a "
                           f"negative power is unbounded", left.loc, "unbounded")
            pts = [_pow(a.low, p), _pow(a.high, p)] + ([0.0] if a.low < 0 < a.high else [])
            lo, hi = min(pts), max(pts)
        if isinstance(a.node, rewards.Const) and isinstance(b.node, rewards.Const):
            v = float(rewards.OPS[op](a.node.value, b.node.value))
            return _Typed(rewards.Const(v), None, v, v)
        node = rewards.Op(op, rewards.OPS[op], (a.node, b.node), dim is not None)
        return _Typed(node, dim, lo, hi)

    def _call(self, t: ir.TCall, args: list[_Typed]) -> _Typed:
        """A function call from typed arguments (name and arity were checked on entry)."""
        fn = rewards.OPS[t.func]
        if t.func in ("norm", "dist"):
            if t.func == "dist":
                dim = self._same_dim(args[0], args[1], t.loc)
                clo, chi = args[0].low - args[1].high, args[0].high - args[1].low
            else:
                dim, clo, chi = args[0].dim, args[0].low, args[0].high
            if dim is None:
                raise _err(f"'{t.func}' needs vector features (declare e.g. 'features p[2] in "
                           f"[0, 1]')", t.loc)
            mlo, mhi = _mag(clo, chi)
            root = math.sqrt(dim)
            lo, hi = root * mlo, root * mhi
            return _Typed(rewards.Op(t.func, fn, tuple(a.node for a in args), False), None,
                          lo, hi)
        for a, src in zip(args, t.args, strict=True):
            if a.dim is not None and t.func in ("min", "max"):
                raise _err(f"'{t.func}' takes scalars; use norm or an index", src.loc)
        if t.func == "abs":
            lo, hi = _mag(args[0].low, args[0].high)
        elif t.func == "sqrt":
            if args[0].low < 0:
                raise _err(f"unbounded operation: sqrt of '{format_term(t.args[0])}', which can "
                           f"be negative (range [{args[0].low:g}, {args[0].high:g}])",
                           t.args[0].loc, "unbounded")
            lo, hi = math.sqrt(args[0].low), math.sqrt(args[0].high)
        elif t.func == "min":
            lo, hi = min(a.low for a in args), min(a.high for a in args)
        else:
            lo, hi = max(a.low for a in args), max(a.high for a in args)
        if all(isinstance(a.node, rewards.Const) for a in args):
            v = float(_fold(fn, [a.node.value for a in args]))  # type: ignore[union-attr]
            return _Typed(rewards.Const(v), None, v, v)
        node = _chain(t.func, fn, [a.node for a in args])
        dim = args[0].dim if t.func == "abs" else None
        return _Typed(node, dim, lo, hi)




def _fold(fn, values):
    acc = values[0]
    if len(values) == 1:
        return fn(acc)
    for v in values[1:]:
        acc = fn(acc, v)
    return acc


def _chain(name: str, fn, nodes: list[rewards.Node]) -> rewards.Node:
    if len(nodes) == 1:
        return rewards.Op(name, fn, (nodes[0],), nodes[0].vector)
    acc = nodes[0]
    for n in nodes[1:]:
        acc = rewards.Op(name, fn, (acc, n), False)
    return acc


def compile_reward(term: ir.Term | None, features: dict[str, ir.FeatureDecl]) -> rewards.Reward:
    """Compile one reward term; raises TermError with a located diagnostic."""
    if term is None:
        return rewards.ZERO
    typed = _Compiler(features).run(term)
    if typed.dim is not None:
        raise _err(f"a reward must be a scalar, but '{format_term(term)}' is a vector of "
                   f"dimension {typed.dim}; use norm(...) or dist(...)", term.loc)
    if not (math.isfinite(typed.low) and math.isfinite(typed.high)):
        raise _err(f"unbounded reward term '{format_term(term)}'", term.loc, "unbounded")
    return rewards.Reward(typed.node, float(typed.low), float(typed.high), format_term(term))
