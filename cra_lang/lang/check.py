"""Static checks of a spec: names, arity, determinism and completeness with witnesses, reachability.

`check` returns every diagnostic it can find (errors and warnings) instead of stopping at the
first, so a user fixes a spec in one round.  Semantic checks run only on rules whose names are
resolved, so one typo does not cascade into noise.
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

from cra_lang.lang import ir
from cra_lang.lang.alphabet import MAX_FULL_PROPOSITIONS, Alphabet
from cra_lang.lang.diagnostics import Diagnostic, Location, did_you_mean
from cra_lang.lang.guards import MAX_COUNTERS, GuardSpace
from cra_lang.lang.terms import TermError, compile_reward


def _names_in_guard(g: ir.Guard | None) -> list[ir.GProp | ir.GZero]:
    """The proposition and counter atoms of a guard, in source order (an iterative walk)."""
    if g is None:
        return []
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
        if not any(s.kind == "accept" for s in spec.states):
            self.error("no accepting state: declare one with 'accept NAME' (the task could never "
                       "be completed)", spec.loc, "no-accept")

    # ------------------------------------------------------------------ rules
    def _unknown(self, what: str, name: str, loc: Location, pool) -> None:
        self.error(f"unknown {what} '{name}'{did_you_mean(name, pool)}", loc, f"unknown-{what}")

    def rules(self) -> None:
        self.resolved: list[ir.Transition] = []
        self.rewards_ok = True
        defaults: dict[str, ir.Transition] = {}
        for t in self.spec.transitions:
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
            if ok:
                self.resolved.append(t)

    # ------------------------------------------------------------------ semantics
    def semantics(self) -> None:
        spec = self.spec
        if any(d.code == "too-large" for d in self.diags):
            return
        alphabet = Alphabet(tuple(self.props), spec.exclusive)
        space = GuardSpace(alphabet, tuple(self.counters))
        by_state: dict[str, list[ir.Transition]] = defaultdict(list)
        for t in self.resolved:
            by_state[t.source].append(t)
        # states with an unresolved rule are skipped: their coverage is unknown
        broken = {t.source for t in spec.transitions if t not in self.resolved}
        satisfiable: list[ir.Transition] = []
        for st in spec.states:
            if st.kind != "normal" or st.name in broken:
                continue
            rules = by_state.get(st.name, [])
            explicit = [(t, space.eval(t.guard)) for t in rules if t.guard is not None]
            default = next((t for t in rules if t.guard is None), None)
            covered = np.zeros(space.shape, dtype=bool)
            for i, (t, m) in enumerate(explicit):
                if not m.any():
                    self.warning("this transition can never fire: its guard is unsatisfiable"
                                 + (" (propositions are exclusive)" if spec.exclusive else ""),
                                 t.loc, "dead-rule")
                    continue
                satisfiable.append(t)
                for t2, m2 in explicit[:i]:
                    both = m & m2
                    if both.any():
                        lab, pat = np.argwhere(both)[0]
                        self.error(
                            f"non-deterministic: this transition and the one on line "
                            f"{t2.loc.line} can both fire from '{st.name}' on "
                            f"{space.describe(int(lab), int(pat))}",
                            t.loc, "nondeterministic", [("the other transition", t2.loc)])
                covered |= m
                self._decrement_warning(t, m, space)
            if default is not None:
                if covered.all():
                    self.warning(f"the 'otherwise' transition of '{st.name}' never fires: the "
                                 f"other transitions cover every input", default.loc,
                                 "dead-rule")
                else:
                    satisfiable.append(default)
                    self._decrement_warning(default, ~covered, space)
            elif not covered.all():
                lab, pat = np.argwhere(~covered)[0]
                missing = int((~covered).sum())
                total = covered.size
                self.error(
                    f"incomplete: no transition of '{st.name}' matches "
                    f"{space.describe(int(lab), int(pat))} ({missing} of {total} inputs "
                    f"unmatched); add a transition or an 'otherwise' rule",
                    st.loc, "incomplete")
        # rules of states we could not analyse still count as edges (over-approximation)
        satisfiable += [t for t in spec.transitions
                        if t.source in broken and t.source in self.states
                        and t.target in self.states]
        self._reachability(satisfiable)

    def _decrement_warning(self, t: ir.Transition, m: np.ndarray, space: GuardSpace) -> None:
        for u in t.updates:
            if u.amount >= 0:
                continue
            ci = space.counter_index[u.counter]
            zero_pats = ~space.zero_bits[:, ci]
            if (m[:, zero_pats]).any():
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
            u = stack.pop()
            for v in succ[u]:
                if v not in seen:
                    seen.add(v)
                    stack.append(v)
        for st in spec.states:
            if st.name not in seen:
                self.warning(f"state '{st.name}' is unreachable from the start state '{start}'",
                             st.loc, "unreachable")
        accepting = [s for s in spec.states if s.kind == "accept"]
        if accepting and not any(s.name in seen for s in accepting):
            broken = any(t not in self.resolved for t in spec.transitions)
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


def _first(decls) -> dict:
    out: dict = {}
    for d in decls:
        out.setdefault(d.name, d)
    return out


def check(spec: ir.Spec) -> list[Diagnostic]:
    """All diagnostics for a spec, errors first in source order, then warnings."""
    c = _Checker(spec)
    c.diags.extend(number_ranges(spec))
    c.declarations()
    c.rules()
    c.semantics()
    order = {"error": 0, "warning": 1, "note": 2}
    return sorted(c.diags, key=lambda d: (order[d.severity], d.location.line, d.location.column))


def has_errors(diags: list[Diagnostic]) -> bool:
    return any(d.severity == "error" for d in diags)
