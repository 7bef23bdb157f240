"""Composition of specs: `import "coffee.cra" as coffee` and `machine both = coffee and mail`.

A composed spec names other specs and combines them with `and`, `or` and `then`
(docs/language.md "Composition").  `compose` resolves the imports (relative to the importing
file, with cycle detection), checks every part, and compiles the expression by product
construction into ONE ordinary `ir.Spec`: only reachable product states, guards that are
conjunctions of the parts' guards (an `otherwise` becomes the negation of its state's other
guards where it meets an explicit guard), merged updates and summed rewards.  Every tool then
works on that spec unchanged, and the printer prints it as a `.cra` that checks.

An `ltlf goal|constraint "FORMULA"` part (lang/ltlf.py) is built over the composition's
alphabet (the parts' propositions and the composing file's own) and composed like an imported
one, except that a constraint, which never completes, counts as completed under `and` while
it has not failed, and may not be a side of `or` or `then`.

Propositions are shared by name; counters and states are namespaced `alias__name`.  Which
pairs of rules can fire together is decided on label sets (numpy, one matrix product per
product state): the parts' counters are disjoint, so a conjunction of two satisfiable guards is
satisfiable exactly when their label sets meet.  Paths from a spec are only ever opened for
reading; nothing from them is executed.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field, replace

from cra_lang.lang import ir
from cra_lang.lang.alphabet import MAX_FULL_PROPOSITIONS, Alphabet
from cra_lang.lang.diagnostics import CraError, Diagnostic, Location, did_you_mean
from cra_lang.lang.guards import GuardSpace
from cra_lang.lang.lazy import lazy_import
from cra_lang.lang.printer import format_composition

np = lazy_import("numpy", globals())  # `cra check` of a plain spec needs no numpy

SEP = "__"
"""Namespace separator: counter `n` of the part imported as `coffee` is `coffee__n`."""
MAX_IMPORT_DEPTH = 64
"""Longest chain of nested imports followed (a chain of distinct files, cycles are errors)."""
MAX_PRODUCT_STATES = 200_000
"""Largest product explored; past it the composition is a located error, not a long wait."""

_DISALLOWED = (("counters", "counters"),
               ("features", "features"), ("states", "states"), ("transitions", "transitions"))


def is_composition(spec: ir.Spec) -> bool:
    """Whether the spec imports others or defines its machine from them."""
    return bool(spec.imports) or spec.composition is not None


# ---------------------------------------------------------------------------- results


@dataclass(frozen=True)
class PartSize:
    """One imported part of a composition, as the size report shows it."""

    alias: str
    path: str
    states: int
    counters: int
    transitions: int


@dataclass(frozen=True)
class SizeReport:
    """Sizes of the parts and of their product, and how long the product took to build."""

    name: str
    expression: str
    parts: tuple[PartSize, ...]
    states: int
    counters: int
    transitions: int
    pairs_explored: int
    seconds: float

    def text(self) -> str:
        rows = [(f"part {p.alias}", _sizes(p.states, p.counters, p.transitions), p.path)
                for p in self.parts]
        rows.append(("product", _sizes(self.states, self.counters, self.transitions),
                     f"{self.pairs_explored} product states explored, built in "
                     f"{self.seconds * 1e3:.1f} ms"))
        w0 = max(len(r[0]) for r in rows)
        w1 = max(len(r[1]) for r in rows)
        lines = [f"composition {self.name} = {self.expression}"]
        lines += [f"  {a.ljust(w0)}  {b.ljust(w1)}  ({c})" for a, b, c in rows]
        return "\n".join(lines) + "\n"


def _sizes(states: int, counters: int, transitions: int) -> str:
    def n(k: int, what: str) -> str:
        return f"{k} {what}{'' if k == 1 else 's'}"

    return f"{n(states, 'state')}, {n(counters, 'counter')}, {n(transitions, 'transition')}"


@dataclass
class Composed:
    """A composition compiled: the product spec, every source text read, the parts' warnings."""

    spec: ir.Spec
    sources: dict[str, str]
    warnings: list[Diagnostic]
    report: SizeReport


# ---------------------------------------------------------------------------- the operands


@dataclass
class PRule:
    """One rule during the construction; `guard` None is `otherwise`."""

    guard: ir.Guard | None
    target: int
    updates: tuple[ir.Update, ...]
    reward: ir.Term | None
    labels: np.ndarray  # bool [L]: the union-alphabet labels on which it can fire
    sure: np.ndarray  # bool [L]: the labels on which it fires whatever the counters are


@dataclass
class Operand:
    """A machine being composed: states (terminal ones have no rules) over the union alphabet."""

    states: list[str]
    kinds: list[str]
    start: int
    rules: list[list[PRule]]
    horizon: int | None
    goal: bool = True  # False: an `ltlf constraint`, which never completes
    timeless: bool = False  # whether it has no horizon of its own (an `ltlf` part)
    explicit_cache: dict[int, ir.Guard | None] = field(default_factory=dict)

    def otherwise_guard(self, u: int, loc: Location) -> ir.Guard | None:
        """`otherwise` of state u as a guard: not (any other guard); None when that is true."""
        if u not in self.explicit_cache:
            gs = [r.guard for r in self.rules[u] if r.guard is not None]
            if not gs:
                self.explicit_cache[u] = None
            else:
                self.explicit_cache[u] = ir.GNot(gs[0] if len(gs) == 1 else
                                                 ir.GOr(tuple(gs), loc), loc)
        return self.explicit_cache[u]


def _rename_guard(g: ir.Guard, counters: dict[str, str], loc: Location) -> ir.Guard:
    """The guard with namespaced counters and every node located at the composition."""

    def combine(n: ir.Guard, args: list) -> ir.Guard:
        if isinstance(n, ir.GConst):
            return ir.GConst(n.value, loc)
        if isinstance(n, ir.GProp):
            return ir.GProp(n.name, loc)
        if isinstance(n, ir.GZero):
            return ir.GZero(counters[n.counter], n.is_zero, loc)
        if isinstance(n, ir.GNot):
            return ir.GNot(args[0], loc)
        return type(n)(tuple(args), loc)

    return ir.fold(g, ir.children, combine)


def _label_projection(union: Alphabet, part: Alphabet) -> np.ndarray:
    """For each union label, the part's label that shows the same propositions."""
    where = {p: i for i, p in enumerate(union.propositions)}
    if union.exclusive:
        proj = np.zeros(union.size, dtype=np.int64)
        for j, p in enumerate(part.propositions):
            proj[where[p] + 1] = j + 1
        return proj
    labels = np.arange(union.size, dtype=np.int64)
    proj = np.zeros(union.size, dtype=np.int64)
    for j, p in enumerate(part.propositions):
        proj |= ((labels >> where[p]) & 1) << j
    return proj


def leaf_operand(spec: ir.Spec, alias: str, union: Alphabet, loc: Location) -> Operand:
    """A checked part, namespaced by its alias, its accepting (rejecting) states merged into
    one: terminal states absorb with reward 0, so which one was entered does not matter."""
    part_alpha = Alphabet(tuple(p.name for p in spec.propositions), spec.exclusive)
    cmap = {c.name: f"{alias}{SEP}{c.name}" for c in spec.counters}
    space = GuardSpace(part_alpha, tuple(c.name for c in spec.counters))
    proj = _label_projection(union, part_alpha)
    first = {k: next((s.name for s in spec.states if s.kind == k), None)
             for k in ("accept", "reject")}
    names = [s.name for s in spec.states if s.kind == "normal" or s.name == first[s.kind]]
    index = {n: i for i, n in enumerate(names)}
    for s in spec.states:
        if s.kind != "normal":
            index[s.name] = index[first[s.kind]]  # type: ignore[index]
    kind_of = {s.name: s.kind for s in spec.states}
    kinds = [kind_of[n] for n in names]
    rules: list[list[PRule]] = [[] for _ in names]
    by_state: dict[str, list[ir.Transition]] = {}
    for t in spec.transitions:
        by_state.setdefault(t.source, []).append(t)
    for name, ts in by_state.items():
        covered = np.zeros(space.shape, dtype=bool)
        out = rules[index[name]]
        for t in ts:
            if t.guard is None:
                continue
            m = space.eval(t.guard)
            covered |= m
            out.append(_leaf_rule(t, _rename_guard(t.guard, cmap, loc), m, proj, index, cmap))
        for t in ts:
            if t.guard is None:
                out.append(_leaf_rule(t, None, ~covered, proj, index, cmap))
    return Operand([f"{alias}{SEP}{n}" for n in names], kinds, index[spec.start],  # type: ignore[index]
                   rules, spec.horizon, timeless=False)


def _leaf_rule(t: ir.Transition, guard: ir.Guard | None, m: np.ndarray, proj: np.ndarray,
               index: dict[str, int], cmap: dict[str, str]) -> PRule:
    updates = tuple(ir.Update(cmap[u.counter], u.amount, u.loc) for u in t.updates)
    return PRule(guard, index[t.target], updates, t.reward, m.any(axis=1)[proj],
                 m.all(axis=1)[proj])


# ---------------------------------------------------------------------------- the products

_ABSORB_KIND = {"and": {("accept", "accept"): "accept"}, "or": {("reject", "reject"): "reject"}}


def _pair_kind(op: str, ka: str, kb: str) -> str:
    """`and`: accepted when both are, failed when one is; `or`: the reverse."""
    if op == "and":
        if "reject" in (ka, kb):
            return "reject"
        return "accept" if ka == kb == "accept" else "normal"
    if "accept" in (ka, kb):
        return "accept"
    return "reject" if ka == kb == "reject" else "normal"


def _kind_rule(op: str, a: Operand, b: Operand):
    """`_pair_kind`, except that in `a and b` a constraint side (`goal` False) that has not
    failed counts as completed: the product completes when the goal side does and fails when
    either side fails.  Two constraints make a constraint (the plain rule never accepts)."""
    if op != "and" or a.goal == b.goal:
        return _pair_kind

    def kind(op: str, ka: str, kb: str) -> str:
        if not a.goal and ka == "normal":
            ka = "accept"
        if not b.goal and kb == "normal":
            kb = "accept"
        return _pair_kind(op, ka, kb)

    return kind


def _conj(a: ir.Guard | None, b: ir.Guard | None, loc: Location) -> ir.Guard | None:
    """a and b, where None is true; flat chains, a conjunct written twice kept once."""
    if a is None or b is None:
        return a if b is None else b
    args: list[ir.Guard] = []
    for g in (*(a.args if isinstance(a, ir.GAnd) else (a,)),
              *(b.args if isinstance(b, ir.GAnd) else (b,))):
        if g not in args:
            args.append(g)
    return args[0] if len(args) == 1 else ir.GAnd(tuple(args), loc)


def _sum(a: ir.Term | None, b: ir.Term | None, loc: Location) -> ir.Term | None:
    """The reward of a step on which both parts move: the sum, folded when constant."""
    if a is None or b is None:
        return a if b is None else b
    if isinstance(a, ir.TNum) and isinstance(b, ir.TNum):
        return ir.TNum(a.value + b.value, loc)
    return ir.TNary(("+",), (a, b), loc)


class _Builder:
    """States of a product under construction: terminal ones merged into one of each kind."""

    def __init__(self) -> None:
        self.states: list[str] = []
        self.kinds: list[str] = []
        self.rules: list[list[PRule]] = []
        self.index: dict[object, int] = {}
        self.todo: list[tuple[object, int]] = []

    def get(self, key: object, name: str, kind: str) -> int:
        if kind != "normal":
            key = kind
            name = "done" if kind == "accept" else "fail"
        i = self.index.get(key)
        if i is None:
            if len(self.states) >= MAX_PRODUCT_STATES:
                raise _TooLarge
            i = self.index[key] = len(self.states)
            self.states.append(name)
            self.kinds.append(kind)
            self.rules.append([])
            if kind == "normal":
                self.todo.append((key, i))
        return i


class _TooLarge(Exception):
    pass


def _side_rules(m: Operand, u: int) -> list[PRule]:
    """The rules of one side; a terminal side stays where it is: `otherwise`, no reward."""
    if m.kinds[u] != "normal":
        ones = np.ones(1, dtype=bool)
        return [PRule(None, u, (), None, ones, ones)]
    return m.rules[u]


class _SideRules:
    """Every rule of one side stacked once: label sets as matrices, a row range per state.

    A terminal state gets one row, its absorbing loop (`otherwise`, no reward)."""

    def __init__(self, m: Operand, n_labels: int):
        self.rules: list[PRule] = []
        self.first: list[int] = []
        for u in range(len(m.states)):
            self.first.append(len(self.rules))
            self.rules.extend(_side_rules(m, u))
        self.first.append(len(self.rules))
        self.labels = np.stack([np.broadcast_to(r.labels, (n_labels,)) for r in self.rules])
        self.unsure = ~np.stack([np.broadcast_to(r.sure, (n_labels,)) for r in self.rules])
        self.f_labels = self.labels.astype(np.float32)
        self.f_unsure = self.unsure.astype(np.float32)

    def rows(self, u: int) -> slice:
        return slice(self.first[u], self.first[u + 1])


MAX_PAIR_MATRIX = 1 << 24
"""Rule pairs decided in one matrix product for all states when there are at most this many;
beyond, per product state (the same numbers, less memory)."""


class _PairTables:
    """Which rule pairs meet, and which conjunct implies the other: matrix products over the
    label sets (float32 counts are exact up to 2^24 labels, above the 2^16 an alphabet has).

    The sides' counters are disjoint, so p implies q exactly when q fires on p's labels
    whatever q's counters are."""

    def __init__(self, a: _SideRules, b: _SideRules):
        self.a, self.b = a, b
        self.whole = len(a.rules) * len(b.rules) <= MAX_PAIR_MATRIX
        if self.whole:
            self.all = self._decide(slice(None), slice(None))

    def _decide(self, ra: slice, rb: slice) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a, b = self.a, self.b
        meet = (a.f_labels[ra] @ b.f_labels[rb].T) > 0
        p_in_q = (a.f_labels[ra] @ b.f_unsure[rb].T) == 0
        q_in_p = (a.f_unsure[ra] @ b.f_labels[rb].T) == 0
        return meet, p_in_q, q_in_p

    def block(self, ua: int, ub: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        ra, rb = self.a.rows(ua), self.b.rows(ub)
        if self.whole:
            return tuple(x[ra, rb] for x in self.all)  # type: ignore[return-value]
        return self._decide(ra, rb)


def _pair_guard(a: Operand, ua: int, p: PRule, b: Operand, ub: int, q: PRule,
                drop: int, loc: Location) -> ir.Guard | None:
    """The guard of the product rule (p, q); None (`otherwise`) when both are `otherwise`:
    with complete parts that pair covers exactly what no other pair does.  `drop` 1 (2)
    leaves out q's (p's) conjunct, implied by the other one."""
    if p.guard is None and q.guard is None:
        return None
    gp = p.guard if p.guard is not None else (
        a.otherwise_guard(ua, loc) if a.kinds[ua] == "normal" else None)
    gq = q.guard if q.guard is not None else (
        b.otherwise_guard(ub, loc) if b.kinds[ub] == "normal" else None)
    if gp is not None and gq is not None:
        if drop == 1:
            gq = None
        elif drop == 2:
            gp = None
    return _conj(gp, gq, loc) or ir.GConst(True, loc)


def pair_product(op: str, a: Operand, b: Operand, n_labels: int,
                 loc: Location) -> tuple[Operand, int]:
    """`a and b` or `a or b`: both run on every step; reachable pairs only.  Returns the
    product and the number of product states explored.  The rule pairs are decided by matrix
    products (`_PairTables`); only the guards themselves are built pair by pair, and the
    product rules' label sets are gathered in one step at the end.  A constraint side counts
    as completed while it runs (`_kind_rule`; `_evaluate` refuses one under `or`/`then`)."""
    out = _Builder()
    pair_kind = _kind_rule(op, a, b)
    start = out.get((a.start, b.start), f"{a.states[a.start]}{SEP}{b.states[b.start]}",
                    pair_kind(op, a.kinds[a.start], b.kinds[b.start]))
    sa, sb = _SideRules(a, n_labels), _SideRules(b, n_labels)
    pairs = _PairTables(sa, sb)
    made: list[PRule] = []
    rows_a: list[np.ndarray] = []
    rows_b: list[np.ndarray] = []
    while out.todo:
        (ua, ub), i = out.todo.pop()  # type: ignore[misc]
        meet, p_in_q, q_in_p = pairs.block(ua, ub)
        xs, ys = np.nonzero(meet)
        drops = np.where(p_in_q[xs, ys], 1, np.where(q_in_p[xs, ys], 2, 0)).tolist()
        xs, ys = xs + sa.first[ua], ys + sb.first[ub]
        rows_a.append(xs)
        rows_b.append(ys)
        for x, y, drop in zip(xs.tolist(), ys.tolist(), drops, strict=True):
            p, q = sa.rules[x], sb.rules[y]
            guard = _pair_guard(a, ua, p, b, ub, q, drop, loc)
            ta, tb = p.target, q.target
            j = out.get((ta, tb), f"{a.states[ta]}{SEP}{b.states[tb]}",
                        pair_kind(op, a.kinds[ta], b.kinds[tb]))
            rule = PRule(guard, j, p.updates + q.updates, _sum(p.reward, q.reward, loc),
                         None, None)  # type: ignore[arg-type]  (set below, batched)
            out.rules[i].append(rule)
            made.append(rule)
    xa, xb = np.concatenate(rows_a), np.concatenate(rows_b)
    labels = sa.labels[xa] & sb.labels[xb]
    sure = ~(sa.unsure[xa] | sb.unsure[xb])
    for k, rule in enumerate(made):
        rule.labels, rule.sure = labels[k], sure[k]
    if a.timeless or b.timeless:  # an `ltlf` part has no horizon: the other side's
        horizon, timeless = (b.horizon, b.timeless) if a.timeless else (a.horizon, False)
    else:
        timeless = False
        horizon = None if a.horizon is None or b.horizon is None else max(a.horizon, b.horizon)
    return Operand(out.states, out.kinds, start, out.rules, horizon, a.goal or b.goal,
                   timeless), len(rows_a)


def then_product(a: Operand, b: Operand) -> tuple[Operand, int]:
    """`a then b`: b starts in its start state on the step after a completes."""
    out = _Builder()

    def node(side: int, u: int) -> int:
        m = a if side == 0 else b
        if side == 0 and m.kinds[u] == "accept":
            side, u, m = 1, b.start, b
        return out.get((side, u), m.states[u], m.kinds[u])

    start = node(0, a.start)
    explored = 0
    while out.todo:
        (side, u), i = out.todo.pop()  # type: ignore[misc]
        explored += 1
        m = a if side == 0 else b
        # a rule that can never fire (the part's check warned about it) is left out
        out.rules[i] = [replace(r, target=node(side, r.target)) for r in m.rules[u]
                        if r.labels.any()]
    horizon = None if a.horizon is None or b.horizon is None else a.horizon + b.horizon
    return Operand(out.states, out.kinds, start, out.rules, horizon,
                   timeless=a.timeless and b.timeless), explored


# ---------------------------------------------------------------------------- imports


@dataclass
class _Part:
    imp: ir.Import
    spec: ir.Spec  # checked; a composition's product
    path: str


@dataclass
class _Resolver:
    """Reads, parses and checks the imports of one composing spec (and theirs, recursively)."""

    sources: dict[str, str]
    stack: tuple[tuple[str, str], ...]  # (real path, shown path) of the files being composed
    errors: list[Diagnostic] = field(default_factory=list)
    warnings: list[Diagnostic] = field(default_factory=list)

    def error(self, msg: str, loc: Location, code: str, notes=()) -> None:
        self.errors.append(Diagnostic("error", msg, loc, tuple(notes), code))

    def parts(self, spec: ir.Spec) -> dict[str, _Part]:
        out: dict[str, _Part] = {}
        base = "." if spec.file.startswith("<") else os.path.dirname(spec.file)
        for imp in spec.imports:
            if imp.alias in out:
                self.error(f"name clash: '{imp.alias}' is imported twice", imp.alias_loc,
                           "name-clash", [("first imported here", out[imp.alias].imp.alias_loc)])
                continue
            part = self.load(imp, os.path.normpath(os.path.join(base, imp.path)))
            if part is not None:
                out[imp.alias] = part
        return out

    def load(self, imp: ir.Import, path: str) -> _Part | None:
        from cra_lang.lang.check import check
        from cra_lang.lang.parser import parse, read_spec

        if not imp.path:
            self.error("empty file name in 'import'", imp.path_loc, "import")
            return None
        if "\0" in imp.path:
            self.error("the file name in 'import' contains a NUL character", imp.path_loc,
                       "import")
            return None
        key = os.path.realpath(path)
        chain = [shown for real, shown in self.stack]
        if any(real == key for real, _ in self.stack):
            first = next(i for i, (real, _) in enumerate(self.stack) if real == key)
            self.error(f"import cycle: {' imports '.join([*chain[first:], path])}",
                       imp.path_loc, "import-cycle")
            return None
        if len(self.stack) > MAX_IMPORT_DEPTH:
            self.error(f"imports nested more than {MAX_IMPORT_DEPTH} deep", imp.path_loc,
                       "import")
            return None
        here = [("imported here", imp.loc)]
        try:
            text = read_spec(path)
        except CraError as err:
            why = err.diagnostics[0].message.removeprefix("cannot read spec: ")
            self.error(f"cannot import '{imp.path}' (looked for {path}): {why}", imp.path_loc,
                       "import")
            return None
        self.sources[path] = text
        try:
            spec = parse(text, path)
            composed = is_composition(spec)
            if composed:
                sub = _compose(spec, text, (*self.stack, (key, path)))
                self.sources.update(sub.sources)
                self.warnings.extend(sub.warnings)
                spec = sub.spec
            diags = check(spec)
        except CraError as err:
            self.sources.update(err.sources)
            self.errors.extend(_noted(d, here) for d in err.diagnostics)
            return None
        errors = [d for d in diags if d.severity == "error"]
        self.errors.extend(_noted(d, here) for d in errors)
        self.warnings.extend(product_warnings(diags) if composed else
                             [d for d in diags if d.severity != "error"])
        return None if errors else _Part(imp, spec, path)


def _noted(d: Diagnostic, notes) -> Diagnostic:
    return replace(d, notes=d.notes + tuple(notes))


def _shape_errors(spec: ir.Spec) -> list[Diagnostic]:
    """A composing spec holds imports, `machine NAME = EXPR`, at most a horizon, and the
    propositions of its `ltlf` parts."""
    out = []

    def err(msg: str, loc: Location) -> None:
        out.append(Diagnostic("error", msg, loc, (), "composition"))

    if spec.composition is None:
        err("'import' without a composition: define the machine with 'machine NAME = EXPR' "
            "(for example 'machine both = a and b')", spec.imports[0].loc)
        return out
    for attr, what in _DISALLOWED:
        items = getattr(spec, attr)
        if items:
            first = items[0]
            err(f"a composed spec cannot declare {what}: its machine is the composition; "
                f"declare them in the imported specs", first.loc)
    if getattr(spec, "continuing", None) is not None:  # a composition's end is its parts'
        err("a composed spec cannot be declared 'continuing': whether it ends is decided by "
            "its parts and operators", spec.continuing.loc)  # type: ignore[attr-defined]
    for key in ("start",):
        s = spec.setting(key)
        if s is not None:
            err(f"a composed spec cannot declare '{key}': the composition fixes it", s.loc)
    return out


def _refs(expr: ir.ComposeExpr) -> list[ir.CRef]:
    return [n for n in _walk(expr) if isinstance(n, ir.CRef)]


def _walk(expr: ir.ComposeExpr) -> list[ir.ComposeExpr]:
    out, stack = [], [expr]
    while stack:
        n = stack.pop()
        out.append(n)
        stack.extend(reversed(ir.compose_children(n)))
    return out


def _expression_errors(spec: ir.Spec, parts: dict[str, _Part], imported: set[str]
                       ) -> tuple[list[Diagnostic], list[Diagnostic]]:
    """Unknown aliases and aliases used twice (errors), unused imports (warnings)."""
    errors, warnings = [], []
    seen: dict[str, ir.CRef] = {}
    for ref in _refs(spec.composition.expr):  # type: ignore[union-attr]
        if ref.alias not in imported:
            errors.append(Diagnostic(
                "error", f"unknown import alias '{ref.alias}'{did_you_mean(ref.alias, imported)}",
                ref.loc, (), "unknown-alias"))
        elif ref.alias in seen:
            errors.append(Diagnostic(
                "error", f"name clash: '{ref.alias}' is used twice in the composition, so its "
                f"counters and states would clash; import the file again under another alias",
                ref.loc, (("first use", seen[ref.alias].loc),), "name-clash"))
        else:
            seen[ref.alias] = ref
    for imp in spec.imports:
        if imp.alias not in seen and imp.alias in parts:
            warnings.append(Diagnostic("warning", f"import '{imp.alias}' is not used in the "
                                       f"composition", imp.alias_loc, (), "unused-import"))
    return errors, warnings


def product_warnings(diags: list[Diagnostic]) -> list[Diagnostic]:
    """The warnings of a product worth showing: a negative-counter warning repeats one that
    the part's own check already gave, once per product rule, so it is left out."""
    return [d for d in diags if d.severity == "warning" and d.code != "negative-counter"]


# ---------------------------------------------------------------------------- shared names


def _own_part(spec: ir.Spec) -> _Part | None:
    """The composing file's own `propositions` (the alphabet of its `ltlf` parts, which
    declare none), as a part that shares them: None when it declares none."""
    if not spec.propositions:
        return None
    loc = spec.propositions[0].loc
    own = replace(spec, imports=(), composition=None, states=(), transitions=())
    return _Part(ir.Import(spec.file, OWN, loc, loc, loc), own, spec.file)


OWN = "this file"
"""How messages name the composing file when its own declarations are at issue."""


def _named(part: _Part) -> str:
    return OWN if part.imp.alias == OWN else f"'{part.imp.alias}'"


def _union_alphabet(leaves: list[_Part]) -> tuple[Alphabet | None, list[Diagnostic]]:
    """Propositions by name, in order of first use; exclusive when every part that declares
    propositions declares them exclusive, an error when some do and some do not."""
    props: list[str] = []
    for part in leaves:
        props += [p.name for p in part.spec.propositions if p.name not in props]
    with_props = [p for p in leaves if p.spec.propositions]
    flags = {p.spec.exclusive for p in with_props}
    if len(flags) > 1:
        a = next(p for p in with_props if p.spec.exclusive)
        b = next(p for p in with_props if not p.spec.exclusive)
        return None, [Diagnostic(
            "error", f"conflicting 'exclusive' declarations: {_named(a)} declares its "
            f"propositions exclusive and {_named(b)} does not; the composition needs one "
            f"alphabet, so declare both exclusive or neither", b.imp.alias_loc,
            (("exclusive here", a.spec.propositions[0].loc),
             ("not exclusive here", b.spec.propositions[0].loc)), "exclusive-conflict")]
    exclusive = flags == {True}
    if not exclusive and len(props) > MAX_FULL_PROPOSITIONS:
        return None, [Diagnostic(
            "error", f"the parts read {len(props)} propositions together, giving 2^{len(props)} "
            f"labels; at most {MAX_FULL_PROPOSITIONS} are supported unless they are declared "
            f"'exclusive'", leaves[0].imp.alias_loc, (), "too-large")]
    return Alphabet(tuple(props), exclusive), []


def _shared_names(leaves: list[_Part]) -> tuple[list[ir.FeatureDecl], list[Diagnostic]]:
    """Features shared by name (declared alike), and name clashes between shared and
    namespaced names (`coffee__n` as a counter of coffee and a proposition of mail)."""
    errors: list[Diagnostic] = []
    features: dict[str, tuple[ir.FeatureDecl, _Part]] = {}
    kinds: dict[str, tuple[str, Location, _Part]] = {}

    def claim(name: str, kind: str, loc: Location, part: _Part) -> None:
        prev = kinds.get(name)
        if prev is None:
            kinds[name] = (kind, loc, part)
        elif prev[0] != kind:
            errors.append(Diagnostic(
                "error", f"name clash: '{name}' is a {prev[0]} of {_named(prev[2])} and a "
                f"{kind} of {_named(part)}", part.imp.alias_loc,
                ((f"the {prev[0]}", prev[1]), (f"the {kind}", loc)), "name-clash"))

    for part in leaves:
        for p in part.spec.propositions:
            claim(p.name, "proposition", p.loc, part)
        for c in part.spec.counters:
            claim(f"{part.imp.alias}{SEP}{c.name}", "counter", c.loc, part)
        for f in part.spec.features:
            claim(f.name, "feature", f.loc, part)
            prev = features.get(f.name)
            if prev is None:
                features[f.name] = (f, part)
            elif (prev[0].dim, prev[0].low, prev[0].high) != (f.dim, f.low, f.high):
                errors.append(Diagnostic(
                    "error", f"feature '{f.name}' is declared differently by "
                    f"'{prev[1].imp.alias}' and '{part.imp.alias}'; shared features must have "
                    f"the same dimension and range", part.imp.alias_loc,
                    (("one declaration", prev[0].loc), ("the other", f.loc)), "name-clash"))
    return [f for f, _ in features.values()], errors


# ---------------------------------------------------------------------------- the product spec


class _Refused(Exception):
    def __init__(self, diagnostic: Diagnostic):
        super().__init__(diagnostic.message)
        self.diagnostic = diagnostic


@dataclass
class _LtlfPart:
    """An `ltlf` part of the expression, built over the composition's alphabet."""

    decl: ir.LtlfDecl
    alias: str
    spec: ir.Spec


def _ltlf_parts(spec: ir.Spec, union: Alphabet, taken: set[str], warnings: list[Diagnostic]
                ) -> tuple[dict[int, _LtlfPart], list[Diagnostic]]:
    """The machine of each `ltlf` part (keyed by `id` of its node), aliased `ltlf`, `ltlf_2`,
    ... in the order they are written; their errors located in the formulas (their warnings
    go to `warnings`)."""
    from cra_lang.lang.ltlf import LtlfError, machine_of

    out: dict[int, _LtlfPart] = {}
    errors: list[Diagnostic] = []
    loc = spec.composition.loc  # type: ignore[union-attr]
    nodes = [n for n in _walk(spec.composition.expr)  # type: ignore[union-attr]
             if isinstance(n, ir.LtlfDecl)]
    for k, decl in enumerate(nodes):
        alias = "ltlf" if k == 0 else f"ltlf_{k + 1}"
        while alias in taken:
            alias += "_"
        taken.add(alias)
        try:
            m = machine_of(decl, union.propositions, union.exclusive)
        except LtlfError as err:
            errors.extend(err.diagnostics)
            continue
        warnings.extend(m.warnings)
        part = ir.Spec(
            file=spec.file, name=alias, horizon=None, start=m.start, exclusive=union.exclusive,
            propositions=tuple(ir.PropositionDecl(p, loc) for p in union.propositions),
            counters=(), features=(), states=m.states, transitions=m.transitions, settings=(),
            loc=decl.loc)
        out[id(decl)] = _LtlfPart(decl, alias, part)
    return out, errors


def _evaluate(expr: ir.ComposeExpr, parts: dict[str, _Part], union: Alphabet,
              loc: Location, ltlf: dict[int, _LtlfPart]) -> tuple[Operand, int]:
    """The operand of an expression, bottom-up without recursion; chains fold left.  A
    constraint (an `ltlf constraint`, or an `and` of them) may only be a side of `and`."""

    def combine(node: ir.ComposeExpr, args: list[tuple[Operand, int]]) -> tuple[Operand, int]:
        if isinstance(node, ir.CRef):
            part = parts[node.alias]
            return leaf_operand(part.spec, node.alias, union, loc), 0
        if isinstance(node, ir.LtlfDecl):
            lp = ltlf[id(node)]
            m = leaf_operand(lp.spec, lp.alias, union, loc)
            return replace(m, goal=node.reading == "goal", timeless=True), 0
        if node.op != "and":
            for sub, (m, _) in zip(node.args, args, strict=True):
                if not m.goal:
                    raise _Refused(Diagnostic(
                        "error", f"a constraint cannot be a side of '{node.op}': it never "
                        f"completes, so only 'and' can carry it (it fails the composition "
                        f"when violated); write it as 'ltlf goal' or move it under 'and'",
                        sub.loc, (), "ltlf-constraint"))
        else:  # constraints last, so that each watches the whole chain until it completes
            args = sorted(args, key=lambda r: not r[0].goal)
        acc, explored = args[0]
        for nxt, n in args[1:]:
            acc, k = (then_product(acc, nxt) if node.op == "then"
                      else pair_product(node.op, acc, nxt, union.size, loc))
            explored += n + k
        return acc, explored

    return ir.fold(expr, ir.compose_children, combine)


def _fresh_names(states: list[str], taken: set[str]) -> list[str]:
    """State names made unique against each other and the shared and counter names."""
    out = []
    for s in states:
        name, k = s, 2
        while name in taken:
            name, k = f"{s}_{k}", k + 1
        taken.add(name)
        out.append(name)
    return out


def _product_spec(spec: ir.Spec, m: Operand, union: Alphabet, leaves: list[_Part],
                  features: list[ir.FeatureDecl]) -> ir.Spec:
    comp = spec.composition
    loc = comp.loc  # type: ignore[union-attr]
    counters = [ir.CounterDecl(f"{p.imp.alias}{SEP}{c.name}", c.initial, loc)
                for p in leaves for c in p.spec.counters]
    taken = {*union.propositions, *(f.name for f in features), *(c.name for c in counters)}
    names = _fresh_names(m.states, taken)
    # states in exploration order, then accepting, then rejecting (it fixes the indices)
    rank = {"normal": 0, "accept": 1, "reject": 2}
    order = sorted(range(len(m.states)), key=lambda u: (rank[m.kinds[u]], u))
    transitions = []
    for u in order:
        for r in m.rules[u]:
            ups = tuple(ir.Update(x.counter, x.amount, loc) for x in r.updates)
            transitions.append(ir.Transition(names[u], names[r.target], r.guard, ups, r.reward,
                                             loc, loc, loc))
    horizon = spec.horizon if spec.setting("horizon") is not None else m.horizon
    settings = [s for s in spec.settings if s.key != "start"]
    settings.append(ir.Setting("start", names[m.start], loc))
    return ir.Spec(
        file=spec.file, name=spec.name, horizon=horizon, start=names[m.start],
        exclusive=union.exclusive,
        propositions=tuple(ir.PropositionDecl(p, loc) for p in union.propositions),
        counters=tuple(counters), features=tuple(replace(f, loc=loc) for f in features),
        states=tuple(ir.StateDecl(names[u], m.kinds[u], loc) for u in order),
        transitions=tuple(transitions), settings=tuple(settings), loc=spec.loc)


def compose(spec: ir.Spec, text: str) -> Composed:
    """Compile a composing spec into one ordinary spec; CraError (located) on any error.

    The product is not checked here: every loader checks the spec it gets, product or not.
    """
    real = os.path.realpath(spec.file) if not spec.file.startswith("<") else spec.file
    return _compose(spec, text, ((real, spec.file),))


def _compose(spec: ir.Spec, text: str, stack: tuple[tuple[str, str], ...]) -> Composed:
    sources = {spec.file: text}
    shape = _shape_errors(spec)
    if shape:
        raise CraError(shape, sources)
    res = _Resolver(sources, stack)
    parts = res.parts(spec)
    expr_errors, unused = _expression_errors(spec, parts, {i.alias for i in spec.imports})
    errors = res.errors + expr_errors
    if errors:
        raise CraError(errors, sources)
    leaves = [parts[r.alias] for r in _refs(spec.composition.expr)]  # type: ignore[union-attr]
    own = _own_part(spec)
    declaring = ([own] if own is not None else []) + leaves
    union, alpha_errors = _union_alphabet(declaring)
    features, name_errors = _shared_names(declaring)
    if alpha_errors or name_errors:
        raise CraError(alpha_errors + name_errors, sources)
    comp = spec.composition
    t0 = time.perf_counter()
    ltlf_warnings: list[Diagnostic] = []
    ltlf, ltlf_errors = _ltlf_parts(spec, union, set(parts) | {i.alias for i in spec.imports},  # type: ignore[arg-type]
                                    ltlf_warnings)
    if ltlf_errors:
        raise CraError(ltlf_errors, sources)
    try:
        m, explored = _evaluate(comp.expr, parts, union, comp.loc, ltlf)  # type: ignore[arg-type, union-attr]
    except _TooLarge:
        raise CraError([Diagnostic(
            "error", f"the product has more than {MAX_PRODUCT_STATES:,} reachable states",
            comp.loc, (), "too-large")], sources) from None  # type: ignore[union-attr]
    except _Refused as err:
        raise CraError([err.diagnostic], sources) from None
    if not m.goal:
        raise CraError([Diagnostic(
            "error", "the composition never completes: every part is an 'ltlf constraint'; "
            "add a goal (an imported task or an 'ltlf goal')", comp.loc, (),  # type: ignore[union-attr]
            "ltlf-constraint")], sources)
    product = _product_spec(spec, m, union, leaves, features)
    seconds = time.perf_counter() - t0
    sizes = {}
    for p in leaves:
        sizes[p.imp.alias] = PartSize(p.imp.alias, p.path, len(p.spec.states),
                                      len(p.spec.counters), len(p.spec.transitions))
    from cra_lang.lang.ltlf import display

    for lp in ltlf.values():
        sizes[lp.alias] = PartSize(lp.alias, display(lp.decl), len(lp.spec.states), 0,
                                   len(lp.spec.transitions))
    order = [n.alias if isinstance(n, ir.CRef) else ltlf[id(n)].alias
             for n in _walk(comp.expr) if isinstance(n, (ir.CRef, ir.LtlfDecl))]  # type: ignore[union-attr]
    report = SizeReport(
        spec.name or "", format_composition(comp.expr),  # type: ignore[union-attr]
        tuple(sizes[a] for a in order),
        len(product.states), len(product.counters), len(product.transitions), explored, seconds)
    return Composed(product, sources, res.warnings + unused + ltlf_warnings, report)
