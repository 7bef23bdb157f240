"""Parameters: `param N = 3 [in 1..10]`, substituted into the IR in this one place.

The parser leaves an `ir.ParamRef` wherever a spec writes a parameter's name instead of an
integer (the horizon, a counter's initial value, an update amount, the `continuing success`
threshold) and a feature reference `TFeature(N)` where a reward term names it.  `resolve`,
called by `parser.parse` right after the tree is built, replaces each by the value in use (the
declared default or a `--param N=V` override), so `check`, `lower` and the analysis only ever
see ordinary numbers.  Source locations are kept: a substituted reward number carries the
location of the name it replaces.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

from cra_lang.lang import ir
from cra_lang.lang.diagnostics import Diagnostic, did_you_mean


class ParamUsageError(ValueError):
    """A `--param` override the spec cannot take (an unknown name): a usage error, exit 2."""


class ParamError(Exception):
    """Located errors found while substituting parameters (out of range, unknown name)."""

    def __init__(self, diagnostics: list[Diagnostic]):
        super().__init__(diagnostics[0].message)
        self.diagnostics = diagnostics


def values_of(spec: ir.Spec) -> dict[str, int]:
    """The parameter values a resolved spec was built with, in declaration order."""
    return {p.name: p.value for p in spec.params}


def resolve(spec: ir.Spec, overrides: Mapping[str, int] | None = None) -> ir.Spec:
    """The spec with every parameter use replaced by its value; raises ParamUsageError for an
    override naming no declared parameter and ParamError for located problems."""
    from cra_lang.lang.check import COUNTER_LIMIT

    overrides = dict(overrides or {})
    decls: dict[str, ir.ParamDecl] = {}
    for p in spec.params:
        decls.setdefault(p.name, p)  # a duplicate is reported by check; the first one wins
    unknown = [n for n in overrides if n not in decls]
    if unknown:
        declared = ", ".join(decls) or "none"
        raise ParamUsageError(f"--param {unknown[0]}: the spec {spec.file} declares no parameter "
                              f"'{unknown[0]}' (its parameters: {declared})")
    errors: list[Diagnostic] = []
    values: dict[str, int] = {}
    new_params = []
    for p in spec.params:
        value = overrides.get(p.name, p.value) if decls[p.name] is p else p.value
        given = p.name in overrides and decls[p.name] is p
        new_params.append(dataclasses.replace(p, value=value, overridden=given))
        values.setdefault(p.name, value)
        errors.extend(_range_errors(p, value, given, COUNTER_LIMIT))
    if not spec.params and not _has_refs(spec):
        return spec
    sub = _Substitution(values, errors)
    out = dataclasses.replace(
        spec,
        horizon=sub.integer(spec.horizon),
        counters=tuple(dataclasses.replace(c, initial=sub.integer(c.initial))
                       for c in spec.counters),
        transitions=tuple(sub.transition(t) for t in spec.transitions),
        continuing=sub.continuing(spec.continuing),
        params=tuple(new_params),
    )
    if errors:
        raise ParamError(errors)
    return out


def _range_errors(p: ir.ParamDecl, value: int, given: bool, limit: int) -> list[Diagnostic]:
    """The declared range must be non-empty and hold the value; every value fits a counter."""
    how = f" (set by --param {p.name}={value})" if given else ""
    if p.low is not None and p.high is not None:
        if p.low > p.high:
            return [Diagnostic("error", f"empty range {p.low}..{p.high} for parameter "
                               f"'{p.name}'", p.loc, code="param-range")]
        if not p.low <= value <= p.high:
            return [Diagnostic("error", f"parameter '{p.name}' = {value} is outside its range "
                               f"{p.low}..{p.high}{how}", p.loc, code="param-range")]
    if abs(value) >= limit:
        return [Diagnostic("error", f"parameter '{p.name}' = {value} is out of range: integers "
                           f"must be below 2^62 = {limit} in magnitude{how}", p.loc,
                           code="number-range")]
    return []


def _has_refs(spec: ir.Spec) -> bool:
    """Whether any ParamRef is left to resolve (a spec may use a name it never declared)."""
    ints = [spec.horizon, *(c.initial for c in spec.counters),
            *(u.amount for t in spec.transitions for u in t.updates)]
    if spec.continuing is not None:
        ints.append(spec.continuing.threshold)  # type: ignore[arg-type]
    return any(isinstance(v, ir.ParamRef) for v in ints)


@dataclasses.dataclass
class _Substitution:
    values: dict[str, int]
    errors: list[Diagnostic]

    def integer(self, v):
        """An int (or None) for an int, None or ParamRef; an unknown name is an error (0)."""
        if not isinstance(v, ir.ParamRef):
            return v
        if v.name not in self.values:
            self.errors.append(Diagnostic(
                "error", f"unknown parameter '{v.name}'{did_you_mean(v.name, self.values)}: "
                f"declare it with 'param {v.name} = VALUE'", v.loc, code="unknown-parameter"))
            return 0
        value = self.values[v.name]
        return -value if v.negate else value

    def continuing(self, c: ir.Continuing | None) -> ir.Continuing | None:
        if c is None or not isinstance(c.threshold, ir.ParamRef):
            return c
        return dataclasses.replace(c, threshold=float(self.integer(c.threshold)))

    def transition(self, t: ir.Transition) -> ir.Transition:
        updates = tuple(dataclasses.replace(u, amount=self.integer(u.amount))
                        if isinstance(u.amount, ir.ParamRef) else u for u in t.updates)
        reward = t.reward
        if reward is not None and self.values and any(
                isinstance(n, ir.TFeature) and n.index is None and n.name in self.values
                for n in ir.walk(reward)):
            reward = ir.fold(reward, ir.children, self._term)
        if updates == t.updates and reward is t.reward:
            return t
        return dataclasses.replace(t, updates=updates, reward=reward)

    def _term(self, node: ir.Term, kids: list[ir.Term]) -> ir.Term:
        """One node of a reward term rebuilt over its substituted children."""
        if isinstance(node, ir.TFeature):
            if node.index is None and node.name in self.values:
                return ir.TNum(float(self.values[node.name]), node.loc)
            return node
        if isinstance(node, ir.TUnary):
            return dataclasses.replace(node, arg=kids[0])
        if isinstance(node, ir.TBinary):
            return dataclasses.replace(node, left=kids[0], right=kids[1])
        if isinstance(node, (ir.TNary, ir.TCall)):
            return dataclasses.replace(node, args=tuple(kids))
        return node


def parse_assignment(text: str) -> tuple[str, list[int]]:
    """`N=5` or `N=1,2,3` (a sweep) -> (name, values); ValueError with a one-line reason."""
    name, sep, rhs = text.partition("=")
    name = name.strip()
    if not sep or not name.isidentifier():
        raise ValueError(f"--param {text!r}: expected NAME=INTEGER (e.g. N=5 or N=1,2,3)")
    values = []
    for part in rhs.split(","):
        part = part.strip()
        body = part[1:] if part[:1] in "+-" else part
        if not body.isdigit() or not body.isascii() or len(body) > 19:
            raise ValueError(f"--param {name}={rhs}: {part!r} is not an integer")
        values.append(int(part))
    return name, values
