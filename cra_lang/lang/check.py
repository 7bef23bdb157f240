"""Static checks of a spec: names, arity, determinism and completeness with witnesses, reachability.

`check` returns every diagnostic it can find (errors and warnings) instead of stopping at the
first, so a user fixes a spec in one round.  Semantic checks run only on rules whose names are
resolved, so one typo does not cascade into noise.
"""

from __future__ import annotations

import math
from collections import defaultdict

from cra_lang.lang import ir
from cra_lang.lang.alphabet import MAX_FULL_PROPOSITIONS, Alphabet
from cra_lang.lang.bdd import FALSE
from cra_lang.lang.diagnostics import Diagnostic, Location, did_you_mean
from cra_lang.lang.gcpause import no_gc
from cra_lang.lang.guards import (
    MAX_COUNTERS,
    TABLE_BUDGET_BYTES,
    StateSpace,
    SymbolicSpace,
    guard_key,
    table_bytes,
)
from cra_lang.lang.terms import TermError, compile_reward


def _names_in_guard(g: ir.Guard | None) -> list[ir.GProp | ir.GZero]:
    """The proposition and counter atoms of a guard, in source order (an iterative walk)."""
    if g is None:
        return []
    if g.__class__ is ir.GProp or g.__class__ is ir.GZero:  # most guards: no walk
        return [g]
    return [n for n in ir.walk(g) if isinstance(n, (ir.GProp, ir.GZero))]


class _Checker:
    def __init__(self, spec: ir.Spec):
        self.spec = spec
        self.diags: list[Diagnostic] = []

    def error(self, msg: str, loc: Location, code: str, notes=()) -> None:
        self.diags.append(Diagnostic("error", msg, loc, tuple(notes), code))

    def warning(self, msg: str, loc: Location, code: str, notes=()) -> None:
        self.diags.append(Diagnostic("warning", msg, loc, tuple(notes), code))

    # ------------------------------------------------------------------ declarations
    def declarations(self) -> None:
        spec = self.spec
        seen_settings: dict[str, ir.Setting] = {}
        for s in spec.settings:
            if s.key in seen_settings:
                self.error(f"duplicate '{s.key}' declaration", s.loc, "duplicate",
                           [("first declared here", seen_settings[s.key].loc)])
            else:
                seen_settings[s.key] = s
        if spec.name is None:
            self.warning("missing 'machine NAME' declaration; the file name is used",
                         spec.loc, "no-name")
        if spec.horizon is not None and spec.horizon <= 0:
            hz = spec.setting("horizon")
            self.error("the horizon must be a positive number of steps",
                       hz.loc if hz else spec.loc, "horizon")

        self.kinds: dict[str, tuple[str, Location]] = {}
        decls: list[tuple[str, str, Location]] = (
            [("proposition", p.name, p.loc) for p in spec.propositions]
            + [("counter", c.name, c.loc) for c in spec.counters]
            + [("feature", f.name, f.loc) for f in spec.features]
            + [("state", s.name, s.loc) for s in spec.states]
            + [("parameter", p.name, p.loc) for p in spec.params]
        )
        for kind, name, loc in decls:
            if name in self.kinds:
                prev_kind, prev_loc = self.kinds[name]
                what = f"duplicate {kind} '{name}'" if prev_kind == kind else (
                    f"'{name}' is declared as a {kind} and as a {prev_kind}")
                self.error(what, loc, "duplicate", [("first declared here", prev_loc)])
            else:
                self.kinds[name] = (kind, loc)

        # the first declaration of a name wins, so a duplicate does not cascade
        self.props = _first(spec.propositions)
        self.counters = _first(spec.counters)
        self.features = _first(spec.features)
        self.states = _first(spec.states)
        if not spec.exclusive and len(self.props) > MAX_FULL_PROPOSITIONS:
            self.error(f"{len(self.props)} propositions give 2^{len(self.props)} labels; at most "
                       f"{MAX_FULL_PROPOSITIONS} are supported unless they are declared "
                       f"'exclusive'", spec.propositions[MAX_FULL_PROPOSITIONS].loc, "too-large")
        if len(self.counters) > MAX_COUNTERS:
            self.error(f"at most {MAX_COUNTERS} counters are supported",
                       spec.counters[MAX_COUNTERS].loc, "too-large")
        for f in spec.features:
            if f.low > f.high:
                self.error(f"empty range [{f.low:g}, {f.high:g}] for feature '{f.name}'",
                           f.loc, "feature-range")
            if f.dim is not None and f.dim < 1:
                self.error(f"feature '{f.name}' must have dimension >= 1", f.loc,
                           "feature-range")

        start_decl = spec.setting("start")
        start_loc = start_decl.loc if start_decl else spec.loc
        if spec.start is None:
            self.error("missing 'start STATE' declaration", spec.loc, "no-start")
        elif spec.start not in self.states:
            self.error(f"unknown start state '{spec.start}'"
                       f"{did_you_mean(spec.start, self.states)}", start_loc, "unknown-state")
        elif self.states[spec.start].kind != "normal":
            self.error(f"the start state '{spec.start}' is terminal; declare it in 'states'",
                       start_loc, "start-terminal")
        if spec.continuing is None and not any(s.kind == "accept" for s in spec.states):
            self.error("no accepting state: declare one with 'accept NAME' (the task could never "
                       "be completed), or declare a task without one 'continuing'", spec.loc,
                       "no-accept")
        self._continuing()

    def _continuing(self) -> None:
        """A continuing task succeeds by return: its threshold must be a finite number, and
        some transition must pay a reward, else no episode could ever succeed."""
        c = self.spec.continuing
        if c is None:
            return
        if isinstance(c.threshold, float) and not math.isfinite(c.threshold):
            self.error("the 'continuing success' threshold must be a finite number", c.loc,
                       "number-range")
        if not any(t.reward is not None for t in self.spec.transitions):
            self.warning("this continuing task pays no reward, so its return is always 0 and "
                         "no episode can succeed", c.loc, "no-reward")

    # ------------------------------------------------------------------ rules
    def _unknown(self, what: str, name: str, loc: Location, pool) -> None:
        self.error(f"unknown {what} '{name}'{did_you_mean(name, pool)}", loc, f"unknown-{what}")

    def rules(self) -> None:
        self.resolved: list[ir.Transition] = []
        # ids of resolved rules: membership must be O(1), a list scan made checks quadratic
        self.resolved_ids: set[int] = set()
        self.rewards_ok = True
        defaults: dict[str, ir.Transition] = {}
        states, props, resolved, resolved_ids = (self.states, self.props, self.resolved,
                                                 self.resolved_ids)
        gprop = ir.GProp
        for t in self.spec.transitions:
            # the commonest rule, checked without building anything: known states, a plain
            # proposition or 'otherwise' (the first of its state), no updates, no reward; the
            # full check below would find nothing to say about it either
            src, g = states.get(t.source), t.guard
            if (src is not None and src.kind == "normal" and t.target in states
                    and not t.updates and t.reward is None
                    and ((g.__class__ is gprop and g.name in props)  # type: ignore[union-attr]
                         or (g is None and t.source not in defaults))):
                if g is None:
                    defaults[t.source] = t
                resolved.append(t)
                resolved_ids.add(id(t))
                continue
            if self._rule_ok(t, defaults):
                resolved.append(t)
                resolved_ids.add(id(t))

    def _rule_ok(self, t: ir.Transition, defaults: dict[str, ir.Transition]) -> bool:
        """Names, updates and reward of one rule, with an error for each problem; True when
        the rule is resolved (its semantics can be checked)."""
        ok = True
        for name, loc in ((t.source, t.source_loc), (t.target, t.target_loc)):
            if name not in self.states:
                hint = ""
                kind = self.kinds.get(name)
                if kind:
                    hint = f" ('{name}' is a {kind[0]})"
                self.error(f"unknown state '{name}'{did_you_mean(name, self.states)}{hint}",
                           loc, "unknown-state")
                ok = False
        src = self.states.get(t.source)
        if src is not None and src.kind != "normal":
            self.error(f"transition out of terminal state '{t.source}' ({src.kind}ing "
                       f"states end the episode)", t.source_loc, "from-terminal",
                       [("declared terminal here", src.loc)])
            ok = False
        for atom in _names_in_guard(t.guard):
            if isinstance(atom, ir.GProp) and atom.name not in self.props:
                if atom.name in self.counters:
                    self.error(f"'{atom.name}' is a counter, not a proposition; test it with "
                               f"'{atom.name} == 0' or '{atom.name} != 0'", atom.loc,
                               "unknown-proposition")
                else:
                    self._unknown("proposition", atom.name, atom.loc, self.props)
                ok = False
            elif isinstance(atom, ir.GZero) and atom.counter not in self.counters:
                self._unknown("counter", atom.counter, atom.loc, self.counters)
                ok = False
        seen_updates: dict[str, ir.Update] = {}
        for u in t.updates:
            if u.counter not in self.counters:
                self._unknown("counter", u.counter, u.loc, self.counters)
                ok = False
            elif u.counter in seen_updates:
                self.error(f"counter '{u.counter}' is updated twice in one transition",
                           u.loc, "duplicate", [("first update", seen_updates[u.counter].loc)])
                ok = False
            else:
                seen_updates[u.counter] = u
        if t.reward is not None:
            try:
                compile_reward(t.reward, self.features)
            except TermError as err:
                self.diags.append(err.diagnostic)
                self.rewards_ok = False
        if t.guard is None and src is not None:
            if t.source in defaults:
                self.error(f"state '{t.source}' has two 'otherwise' transitions", t.loc,
                           "duplicate", [("first 'otherwise'", defaults[t.source].loc)])
                ok = False
            else:
                defaults[t.source] = t
        return ok

    # ------------------------------------------------------------------ table budget
    def table_budget(self) -> None:
        """The compiled tables must fit TABLE_BUDGET_BYTES, so that check-ok implies compile-ok."""
        spec = self.spec
        if any(d.code == "too-large" for d in self.diags):
            return
        n_labels = Alphabet(tuple(self.props), spec.exclusive).size
        k = len(self.counters)
        need = table_bytes(len(spec.states), n_labels, k)
        if need <= TABLE_BUDGET_BYTES:
            return
        fixes = []
        if not spec.exclusive and self.props:
            fixes.append("declare the propositions 'exclusive' if at most one holds per step")
        if k:
            fixes.append("use fewer counters")
        fixes.append("use fewer states")
        where = (spec.propositions[0].loc if not spec.exclusive and self.props
                 else spec.counters[0].loc if spec.counters
                 else spec.states[0].loc if spec.states else spec.loc)
        self.error(f"the compiled machine's tables would take {_size(need)} ({len(spec.states)} "
                   f"states x {n_labels} labels x 2^{k} zero patterns), over the "
                   f"{_size(TABLE_BUDGET_BYTES)} budget; " + ", or ".join(fixes),
                   where, "table-budget")

    # ------------------------------------------------------------------ semantics
    def semantics(self) -> None:
        spec = self.spec
        if any(d.code == "too-large" for d in self.diags):
            return
        space = SymbolicSpace(Alphabet(tuple(self.props), spec.exclusive),
                              tuple(self.counters))
        self._summaries: dict[tuple, tuple] = {}
        by_state: dict[str, list[ir.Transition]] = defaultdict(list)
        for t in self.resolved:
            by_state[t.source].append(t)
        # states with an unresolved rule are skipped: their coverage is unknown
        broken = set() if len(self.resolved) == len(spec.transitions) else {
            t.source for t in spec.transitions if id(t) not in self.resolved_ids}
        satisfiable: list[ir.Transition] = []
        for st in spec.states:
            if st.kind != "normal" or st.name in broken:
                continue
            satisfiable += self._state_rules(st, by_state.get(st.name, []), space)
        # rules of states we could not analyse still count as edges (over-approximation)
        if broken:
            satisfiable += [t for t in spec.transitions
                            if t.source in broken and t.source in self.states
                            and t.target in self.states]
        self._reachability(satisfiable)

    def _state_rules(self, st: ir.StateDecl, rules: list[ir.Transition],
                     space: SymbolicSpace) -> list[ir.Transition]:
        """Determinism, completeness and dead rules of one state; returns its live rules.

        Decided on BDDs over the inputs the state's guards distinguish; overlaps are searched
        pair by pair only in a state where some input is covered twice, and only for a rule
        that meets the union of the earlier ones.
        """
        spec = self.spec
        guarded = [t for t in rules if t.guard is not None]
        default = None
        if len(guarded) < len(rules):
            default = next(t for t in rules if t.guard is None)
        view, masks, overlap, gap, clean = self._summary(guarded, default is not None, space)
        if clean and not any(t.updates for t in rules):
            # nothing to report (no dead rule, no overlap, no gap, no decrement): every rule
            # is live, as the loop below would find
            return [*guarded, default] if default is not None else guarded
        bdd = view.bdd
        explicit = list(zip(guarded, masks, strict=True))
        live: list[ir.Transition] = []
        earlier = FALSE
        for i, (t, m) in enumerate(explicit):
            if m == FALSE:
                self.warning("this transition can never fire: its guard is unsatisfiable"
                             + (" (propositions are exclusive)" if spec.exclusive else ""),
                             t.loc, "dead-rule")
                continue
            live.append(t)
            if overlap != FALSE and bdd.conj(m, earlier) != FALSE:
                for t2, m2 in explicit[:i]:
                    common = bdd.conj(m, m2)
                    both = view.witness(common)
                    if both is not None:
                        notes = [("the other transition", t2.loc)]
                        notes += self._exclusive_hint(view, common, both[0])
                        self.error(
                            f"non-deterministic: this transition and the one on line "
                            f"{t2.loc.line} can both fire from '{st.name}' on "
                            f"{view.describe(*both)}",
                            t.loc, "nondeterministic", notes)
            if overlap != FALSE:
                earlier = bdd.disj(earlier, m)
            if t.updates:
                self._decrement_warning(t, m, view)
        if default is not None:
            if gap == FALSE:
                self.warning(f"the 'otherwise' transition of '{st.name}' never fires: the "
                             f"other transitions cover every input", default.loc, "dead-rule")
            else:
                live.append(default)
                if default.updates:
                    self._decrement_warning(default, gap, view)
        elif gap != FALSE:
            lab, pat = view.witness(gap)  # type: ignore[misc]
            self.error(
                f"incomplete: no transition of '{st.name}' matches "
                f"{view.describe(lab, pat)} ({view.count(gap)} of {view.total} inputs "
                f"unmatched); add a transition or an 'otherwise' rule",
                st.loc, "incomplete")
        return live

    def _exclusive_hint(self, view: StateSpace, common: int, label: int
                        ) -> list[tuple[str, Location]]:
        """Two rules that overlap only where several propositions hold at once (`on corner`,
        `on goal`) are usually meant for propositions that never do: say `exclusive`."""
        spec = self.spec
        if spec.exclusive or not spec.propositions:
            return []
        if view.bdd.conj(common, view.space.at_most_one()) != FALSE:
            return []
        held = [p for p in view.space.alphabet.propositions
                if p in view.space.alphabet.label(label)]
        names = ", ".join(p.name for p in spec.propositions)
        return [(f"the rules overlap only when {' and '.join(held)} hold together; if they "
                 f"never do, declare the propositions exclusive (`propositions {names} "
                 f"exclusive`)", spec.propositions[0].loc)]

    def _summary(self, guarded: list[ir.Transition], has_default: bool, space: SymbolicSpace
                 ) -> tuple[StateSpace, list[int], int, int, bool]:
        """(view, guard masks, inputs covered twice, gap, clean) of a state's rules.

        Memoised by the guards' structure (`guard_key`) and whether there is an 'otherwise':
        that is all these depend on, and a generated spec repeats a few shapes in thousands
        of states.  `clean`: no guard is unsatisfiable, none overlaps another, and the gap is
        empty exactly when there is no 'otherwise' (nothing the state's checks would report,
        decrements aside); the diagnostics themselves are made per state, with its own
        locations."""
        keys = tuple(guard_key(t.guard) for t in guarded)  # type: ignore[arg-type]
        shape = None if None in keys else (keys, has_default)
        out = None if shape is None else self._summaries.get(shape)
        if out is None:
            view = space.state([t.guard for t in guarded])  # type: ignore[misc]
            masks = [view.guard(t.guard) for t in guarded]
            # the union and "covered twice" in a balanced tree: cheap when there is no overlap
            covered, overlap = view.union_and_overlap(masks)
            gap = view.complement(covered)  # the inputs no explicit rule matches
            clean = (overlap == FALSE and FALSE not in masks
                     and (gap != FALSE) == has_default)
            out = (view, masks, overlap, gap, clean)
            if shape is not None:
                self._summaries[shape] = out
        return out

    def _decrement_warning(self, t: ir.Transition, m: int, view: StateSpace) -> None:
        for u in t.updates:
            if u.amount >= 0:
                continue
            if view.when_zero(m, u.counter) != FALSE:
                self.warning(f"this transition can fire when '{u.counter}' == 0, making it "
                             f"negative; add '{u.counter} != 0' to the guard if that is not meant",
                             u.loc, "negative-counter")

    def _reachability(self, rules: list[ir.Transition]) -> None:
        spec = self.spec
        start = spec.start
        if start not in self.states or any(d.code in ("unknown-state",) for d in self.diags):
            return
        if self.states[start].kind != "normal":
            return
        succ: dict[str, set[str]] = defaultdict(set)
        for t in rules:
            succ[t.source].add(t.target)
        seen = {start}
        stack = [start]
        while stack:
            for v in succ.get(stack.pop(), ()):
                if v not in seen:
                    seen.add(v)
                    stack.append(v)
        for st in spec.states:
            if st.name not in seen:
                self.warning(f"state '{st.name}' is unreachable from the start state '{start}'",
                             st.loc, "unreachable")
        accepting = [s for s in spec.states if s.kind == "accept"]
        if accepting and spec.continuing is None and not any(s.name in seen for s in accepting):
            broken = len(self.resolved_ids) < len(spec.transitions)
            if not broken:
                start_decl = spec.setting("start")
                self.error("no accepting state is reachable from the start state: the task can "
                           "never be completed", start_decl.loc if start_decl else spec.loc,
                           "no-accept-reachable",
                           [(f"accepting state '{s.name}'", s.loc) for s in accepting])


COUNTER_LIMIT = 1 << 62
"""Counters are int64 (`Machine.initial_counters`, `Machine.delta`); the analysis keeps one bit
of headroom (`configurations.INT64_SAFE`), so every counter value must stay below 2^62."""
MAX_FEATURE_DIM = 1 << 16


def number_ranges(spec: ir.Spec) -> list[Diagnostic]:
    """Every integer fits what the machine stores, so a spec that checks also compiles.

    Initial values, increments and the horizon must be below 2^62 in magnitude, and with a
    horizon H so must the largest counter value reachable in an episode, Γ = max|c0| + H·max|δ|
    (`configurations.gamma_bound`).  Feature ranges must be finite.
    """
    out: list[Diagnostic] = []

    def too_big(what: str, value: int, loc: Location) -> None:
        out.append(Diagnostic("error", f"{what} {value} is out of range: counters are 64-bit "
                              f"integers and |value| must be below 2^62 = {COUNTER_LIMIT}", loc,
                              code="number-range"))

    for c in spec.counters:
        if abs(c.initial) >= COUNTER_LIMIT:
            too_big(f"the initial value of '{c.name}'", c.initial, c.loc)
    for t in spec.transitions:
        for u in t.updates:
            if abs(u.amount) >= COUNTER_LIMIT:
                too_big(f"the increment of '{u.counter}'", u.amount, u.loc)
    hz = spec.setting("horizon")
    if spec.horizon is not None and hz is not None:
        if spec.horizon >= COUNTER_LIMIT:
            out.append(Diagnostic("error", f"the horizon {spec.horizon} is out of range "
                                  f"(below 2^62 = {COUNTER_LIMIT} steps)", hz.loc,
                                  code="number-range"))
        elif not out and spec.horizon > 0:
            out.extend(_gamma_fits(spec, hz.loc))
    for f in spec.features:
        if not (math.isfinite(f.low) and math.isfinite(f.high)):
            out.append(Diagnostic("error", f"the range of feature '{f.name}' must be finite",
                                  f.loc, code="number-range"))
        if f.dim is not None and f.dim > MAX_FEATURE_DIM:
            out.append(Diagnostic("error", f"feature '{f.name}' has dimension {f.dim}; at most "
                                  f"{MAX_FEATURE_DIM} are supported", f.loc,
                                  code="number-range"))
    return out


def _gamma_fits(spec: ir.Spec, loc: Location) -> list[Diagnostic]:
    """Γ = max|c0| + H·max|δ| < 2^62, else one error at the horizon."""
    c0 = max((abs(c.initial) for c in spec.counters), default=0)
    step = max((abs(u.amount) for t in spec.transitions for u in t.updates), default=0)
    gamma = c0 + spec.horizon * step  # type: ignore[operator]
    if gamma < COUNTER_LIMIT:
        return []
    return [Diagnostic(
        "error", f"over the horizon of {spec.horizon} steps a counter could reach "
        f"{c0} + {spec.horizon} x {step} = {gamma}, beyond the range of counters (below "
        f"2^62 = {COUNTER_LIMIT}); "
        f"lower the horizon or the increments", loc, code="number-range")]


def _size(n: int) -> str:
    for unit, scale in (("GiB", 1 << 30), ("MiB", 1 << 20)):
        if n >= scale:
            return f"{n / scale:,.1f} {unit}"
    return f"{n:,} bytes"


def _first(decls) -> dict:
    out: dict = {}
    for d in decls:
        out.setdefault(d.name, d)
    return out


def check(spec: ir.Spec) -> list[Diagnostic]:
    """All diagnostics for a spec, errors first in source order, then warnings."""
    with no_gc():  # as when parsing: ~10 objects per rule, no cycles among them
        c = _Checker(spec)
        c.diags.extend(number_ranges(spec))
        c.diags.extend(spec.warnings)
        c.declarations()
        c.table_budget()
        c.rules()
        c.semantics()
    return in_report_order(c.diags)


SEVERITY_ORDER = {"error": 0, "warning": 1, "note": 2}


def in_report_order(diags: list[Diagnostic]) -> list[Diagnostic]:
    """Errors first, then warnings, then notes; each in source order."""
    return sorted(diags, key=lambda d: (SEVERITY_ORDER[d.severity], d.location.line,
                                        d.location.column))


def has_errors(diags: list[Diagnostic]) -> bool:
    return any(d.severity == "error" for d in diags)
