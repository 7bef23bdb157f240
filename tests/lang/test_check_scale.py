"""The symbolic (BDD) determinism/completeness decision against the dense brute force it replaced.

`BruteForce` is the checker as it was: every guard a boolean matrix over Σ × {0,1}^k, overlaps
and gaps found with `argwhere`.  On random small specs both must give identical diagnostics
(same verdict, same witness, same count).  The other tests pin the scaling cases of issue 10.
"""

from __future__ import annotations

from collections import defaultdict

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cra_lang.bench.check import chain_spec, grid_spec, rm_text
from cra_lang.lang import check as check_mod
from cra_lang.lang import ir
from cra_lang.lang.alphabet import Alphabet
from cra_lang.lang.check import check, in_report_order
from cra_lang.lang.guards import TABLE_BUDGET_BYTES, GuardSpace, pattern_bits, table_bytes
from cra_lang.lang.parser import parse
from cra_lang.machine import lower as lower_mod
from cra_lang.machine.lower import lower

SPARSE_DEFAULT = lower_mod.SPARSE_LABELS


def _dense(g: ir.Guard, labels: np.ndarray, zero_bits: np.ndarray, props: dict, ctrs: dict):
    """The old recursive evaluator over an explicit [L, P] label matrix."""
    if isinstance(g, ir.GConst):
        return np.full((1, 1), g.value)
    if isinstance(g, ir.GProp):
        return labels[:, props[g.name]][:, None]
    if isinstance(g, ir.GZero):
        nz = zero_bits[:, ctrs[g.counter]][None, :]
        return ~nz if g.is_zero else nz
    if isinstance(g, ir.GNot):
        return ~_dense(g.arg, labels, zero_bits, props, ctrs)
    parts = np.broadcast_arrays(*[_dense(a, labels, zero_bits, props, ctrs) for a in g.args])
    red = np.logical_and if isinstance(g, ir.GAnd) else np.logical_or
    return red.reduce(parts)


class BruteForce(check_mod._Checker):
    """The pre-BDD semantics, verbatim up to the evaluator."""

    def semantics(self) -> None:
        spec = self.spec
        if any(d.code == "too-large" for d in self.diags):
            return
        alphabet = Alphabet(tuple(self.props), spec.exclusive)
        space = GuardSpace(alphabet, tuple(self.counters))
        n = len(self.props)
        if spec.exclusive:
            labels = np.zeros((n + 1, n), dtype=bool)
            labels[np.arange(1, n + 1), np.arange(n)] = True
        else:
            labels = ((np.arange(1 << n)[:, None] >> np.arange(n)[None, :]) & 1).astype(bool)
        zb = pattern_bits(len(self.counters))
        pidx = {p: i for i, p in enumerate(self.props)}
        cidx = {c: i for i, c in enumerate(self.counters)}

        def ev(g):
            if g is None:
                return np.ones(space.shape, dtype=bool)
            return np.broadcast_to(_dense(g, labels, zb, pidx, cidx), space.shape)

        by_state: dict[str, list[ir.Transition]] = defaultdict(list)
        for t in self.resolved:
            by_state[t.source].append(t)
        broken = {t.source for t in spec.transitions if t not in self.resolved}
        satisfiable: list[ir.Transition] = []
        for s in spec.states:
            if s.kind != "normal" or s.name in broken:
                continue
            rules = by_state.get(s.name, [])
            explicit = [(t, ev(t.guard)) for t in rules if t.guard is not None]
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
                        notes = [("the other transition", t2.loc)]
                        # the exclusive hint, densely: no overlapping label has <= 1 proposition
                        if not spec.exclusive and n and not both[labels.sum(1) <= 1].any():
                            held = [p for p, on in zip(self.props, labels[lab], strict=True)
                                    if on]
                            names = ", ".join(p.name for p in spec.propositions)
                            notes.append((f"the rules overlap only when {' and '.join(held)} "
                                          f"hold together; if they never do, declare the "
                                          f"propositions exclusive (`propositions {names} "
                                          f"exclusive`)", spec.propositions[0].loc))
                        self.error(
                            f"non-deterministic: this transition and the one on line "
                            f"{t2.loc.line} can both fire from '{s.name}' on "
                            f"{space.describe(int(lab), int(pat))}",
                            t.loc, "nondeterministic", notes)
                covered |= m
                self._dense_decrement(t, m, zb, cidx)
            if default is not None:
                if covered.all():
                    self.warning(f"the 'otherwise' transition of '{s.name}' never fires: the "
                                 f"other transitions cover every input", default.loc,
                                 "dead-rule")
                else:
                    satisfiable.append(default)
                    self._dense_decrement(default, ~covered, zb, cidx)
            elif not covered.all():
                lab, pat = np.argwhere(~covered)[0]
                self.error(
                    f"incomplete: no transition of '{s.name}' matches "
                    f"{space.describe(int(lab), int(pat))} ({int((~covered).sum())} of "
                    f"{covered.size} inputs unmatched); add a transition or an 'otherwise' rule",
                    s.loc, "incomplete")
        satisfiable += [t for t in spec.transitions
                        if t.source in broken and t.source in self.states
                        and t.target in self.states]
        self._reachability(satisfiable)

    def _dense_decrement(self, t, m, zb, cidx) -> None:
        for u in t.updates:
            if u.amount < 0 and m[:, ~zb[:, cidx[u.counter]]].any():
                self.warning(f"this transition can fire when '{u.counter}' == 0, making it "
                             f"negative; add '{u.counter} != 0' to the guard if that is not meant",
                             u.loc, "negative-counter")


def brute_check(spec: ir.Spec):
    c = BruteForce(spec)
    c.declarations()
    c.table_budget()
    c.rules()
    c.semantics()
    return in_report_order(c.diags)


# ---------------------------------------------------------------------------- random specs

PROPS = ("A", "B", "C", "D")
COUNTERS = ("n", "m", "q")


def guards(props: tuple[str, ...], counters: tuple[str, ...]):
    atoms = [st.sampled_from(props)] if props else []
    if counters:
        atoms.append(st.builds(lambda c, z: f"{c} {'==' if z else '!='} 0",
                               st.sampled_from(counters), st.booleans()))
    atoms.append(st.sampled_from(["true", "false"]))
    leaf = st.one_of(*atoms)
    return st.recursive(leaf, lambda sub: st.one_of(
        sub.map(lambda g: f"not ({g})"),
        st.lists(sub, min_size=2, max_size=3).map(lambda gs: "(" + " and ".join(gs) + ")"),
        st.lists(sub, min_size=2, max_size=3).map(lambda gs: "(" + " or ".join(gs) + ")"),
    ), max_leaves=6)


@st.composite
def specs(draw) -> str:
    props = PROPS[: draw(st.integers(0, 4))]
    counters = COUNTERS[: draw(st.integers(0, 3))]
    exclusive = draw(st.booleans()) and bool(props)
    states = [f"u{i}" for i in range(draw(st.integers(1, 3)))]
    targets = [*states, "done", "fail"]
    lines = ["machine rnd"]
    if props:
        lines.append("propositions " + ", ".join(props) + (" exclusive" if exclusive else ""))
    if counters:
        lines.append("counters " + ", ".join(counters))
    lines += ["states " + ", ".join(states), "start u0", "accept done", "reject fail"]
    for s in states:
        for _ in range(draw(st.integers(0, 4))):
            upd = ""
            if counters and draw(st.booleans()):
                c = draw(st.sampled_from(counters))
                upd = f" do {c} {draw(st.sampled_from(['+=', '-=']))} 1"
            lines.append(f"{s} -> {draw(st.sampled_from(targets))} on "
                         f"{draw(guards(props, counters))}{upd}")
        if draw(st.booleans()):
            lines.append(f"{s} -> {draw(st.sampled_from(targets))} otherwise")
    return "\n".join(lines) + "\n"


def _rendered(diags):
    return [(d.severity, d.code, d.message, d.location.line, d.location.column,
             tuple((n, loc.line if loc else None) for n, loc in d.notes)) for d in diags]


@pytest.mark.slow
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(specs())
def test_symbolic_decision_matches_brute_force(text: str):
    spec = parse(text, "rnd.cra")
    assert _rendered(check(spec)) == _rendered(brute_check(spec))


def test_exclusive_witness_is_an_unmentioned_class_representative():
    # the gap is every label but {B}; the smallest is ∅, counted with C and D
    text = ("machine w\npropositions A, B, C, D exclusive\nstates u\nstart u\naccept done\n"
            "u -> done on B\n")
    spec = parse(text, "w.cra")
    msgs = [d.message for d in check(spec) if d.code == "incomplete"]
    assert msgs == [d.message for d in brute_check(spec) if d.code == "incomplete"]
    assert "label {} (4 of 5 inputs unmatched)" in msgs[0]


# ---------------------------------------------------------------------------- scale cases

def test_sixteen_propositions_sixteen_counters_is_decided_and_over_budget():
    spec = parse(grid_spec(16, 16), "grid.cra")
    diags = check(spec)
    codes = [d.code for d in diags if d.severity == "error"]
    assert codes == ["table-budget"]
    msg = next(d for d in diags if d.code == "table-budget")
    assert "declare the propositions 'exclusive'" in msg.message
    assert "fewer counters" in msg.message
    assert msg.location.line == 3  # the propositions declaration


def test_sixteen_propositions_sixteen_counters_gap_found_symbolically():
    text = grid_spec(16, 16).replace("s0 -> s0 on not (p0 or p1) do c0 += 1\n", "")
    diags = check(parse(text, "grid.cra"))
    gap = [d.message for d in diags if d.code == "incomplete"]
    assert len(gap) == 1
    # the smallest unmatched input: ∅ with every counter zero; half of all inputs without p0/p1
    assert "'s0' matches label {} with c0 == 0," in gap[0]
    assert f"({(1 << 30) * 1} of {1 << 32} inputs unmatched)" in gap[0]


def test_table_budget_matches_what_lower_allocates():
    text = grid_spec(4, 3)
    m = lower(parse(text, "g.cra"))
    allocated = m.next_state.nbytes + m.delta.nbytes + m.reward_id.nbytes + m.rule_id.nbytes
    estimate = table_bytes(m.num_states, m.num_labels, m.num_counters)
    assert allocated <= estimate <= allocated * 1.1
    assert TABLE_BUDGET_BYTES == 256 * 1024 * 1024


def test_budget_boundary_is_exact():
    # 2^10 labels, 4 counters (2^4 patterns): 89 bytes a cell -> 1M cells; states decide
    per_state = table_bytes(1, 1 << 10, 4)
    fit = TABLE_BUDGET_BYTES // per_state
    for n_states, ok in ((fit, True), (fit + 1, False)):
        props = ", ".join(f"p{i}" for i in range(10))
        names = [f"s{i}" for i in range(n_states - 1)]  # plus the accepting state
        lines = ["machine b", f"propositions {props}", "counters a, b, c, d",
                 "states " + ", ".join(names), "start s0", "accept done"]
        lines += [f"{s} -> done otherwise" for s in names]
        diags = check(parse("\n".join(lines) + "\n", "b.cra"))
        assert (not any(d.code == "table-budget" for d in diags)) is ok, n_states


@pytest.mark.slow
def test_many_exclusive_propositions_check_and_compile():
    # 200,000 once tried to allocate an [L, P] matrix of 37 GiB; the benchmark runs that size
    n = 30_000
    text = ("machine big\npropositions " + ", ".join(f"p{i}" for i in range(n)) +
            " exclusive\nstates u\nstart u\naccept done\nu -> done on p5 or p29999\n")
    spec = parse(text, "big.cra")
    gap = [d.message for d in check(spec) if d.code == "incomplete"]
    assert gap == ["incomplete: no transition of 'u' matches label {} "
                   f"({n - 1} of {n + 1} inputs unmatched); add a transition or an "
                   "'otherwise' rule"]
    spec = parse(text + "u -> u otherwise\n", "big.cra")
    m = lower(spec)
    assert m.next_state.shape == (2, n + 1, 1)
    assert m.next_state[0, 6, 0] == 1 and m.next_state[0, n, 0] == 1
    assert m.next_state[0, 7, 0] == 0


def test_long_chain_checks_clean():
    diags = check(parse(chain_spec(3000), "chain.cra"))
    assert diags == []


@pytest.mark.slow
def test_imported_many_disjunct_rm_checks(tmp_path):
    from cra_lang.cli.main import main

    rm = tmp_path / "rm.txt"
    rm.write_text(rm_text(200), encoding="utf-8")
    out = tmp_path / "rm.cra"
    assert main(["import-rm", str(rm), "-o", str(out)]) == 0
    assert main(["check", str(out)]) == 0


def _dense_tables(spec: ir.Spec):
    """The tables as lowering filled them before: one dense [L, Z] mask per rule."""
    m = lower(spec)
    space = GuardSpace(m.alphabet, m.counters)
    sidx = {s: i for i, s in enumerate(m.states)}
    ns = np.repeat(np.arange(m.num_states), m.next_state[0].size).reshape(m.next_state.shape)
    covered = np.zeros(m.next_state.shape, dtype=bool)
    ordered = ([t for t in spec.transitions if t.guard is not None]
               + [t for t in spec.transitions if t.guard is None])
    for t in ordered:
        u = sidx[t.source]
        mask = space.eval(t.guard) & ~covered[u]
        ns[u][mask] = sidx[t.target]
        covered[u] |= mask
    return m, ns


@pytest.mark.slow
@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(specs())
def test_lowering_matches_dense_fill(text: str):
    spec = parse(text, "rnd.cra")
    if any(d.severity == "error" for d in check(spec)):
        return
    lower_mod.SPARSE_LABELS = 1  # the label-sparse fill on every exclusive alphabet
    try:
        m, dense = _dense_tables(spec)
    finally:
        lower_mod.SPARSE_LABELS = SPARSE_DEFAULT
    assert np.array_equal(m.next_state, dense)
    # every cell of a non-terminal state is owned by exactly one rule
    live = ~m.terminal
    assert (m.rule_id[live] >= 0).all()


@pytest.mark.parametrize("sparse_from", [1, 1 << 30])
def test_lowering_a_hub_over_many_exclusive_propositions(monkeypatch, sparse_from):
    monkeypatch.setattr(lower_mod, "SPARSE_LABELS", sparse_from)
    n = 2000
    text = ("machine hub\npropositions " + ", ".join(f"p{i}" for i in range(n)) +
            " exclusive\ncounters c\nstates u\nstart u\naccept done\n" +
            "".join(f"u -> done on p{i} and c == 0\n" for i in range(0, n, 2)) +
            "u -> u on not p1 and c != 0 do c -= 1\nu -> u otherwise do c += 1\n")
    spec = parse(text, "hub.cra")
    assert not any(d.severity == "error" for d in check(spec))
    m, dense = _dense_tables(spec)
    assert np.array_equal(m.next_state, dense)
    assert m.next_state[0, 1, 0] == 1 and m.next_state[0, 2, 0] == 0  # p0 / p1 with c == 0
