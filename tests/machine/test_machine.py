"""The compiled machine agrees with the direct IR interpreter on random specs and traces."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cra_lang
from cra_lang.lang import ir
from cra_lang.lang.check import check
from cra_lang.lang.parser import parse
from cra_lang.lang.printer import format_spec
from tests.interpreter import Interpreter

L = ir.Location("<gen>", 1, 1)
PROPS = ("a", "b", "c")
COUNTERS = ("n", "m")


def guards(props: tuple[str, ...], counters: tuple[str, ...]):
    atoms = st.one_of(
        st.sampled_from(props).map(lambda p: ir.GProp(p, L)),
        st.tuples(st.sampled_from(counters), st.booleans()).map(lambda t: ir.GZero(*t, L))
        if counters else st.nothing(),
        st.booleans().map(lambda b: ir.GConst(b, L)),
    )
    return st.recursive(
        atoms,
        lambda kids: st.one_of(
            kids.map(lambda g: ir.GNot(g, L)),
            st.lists(kids, min_size=2, max_size=3).map(lambda gs: ir.GAnd(tuple(gs), L)),
            st.lists(kids, min_size=2, max_size=3).map(lambda gs: ir.GOr(tuple(gs), L)),
        ),
        max_leaves=6,
    )


@st.composite
def specs(draw):
    """Random deterministic, complete specs: rule i fires on g_i and no earlier g_j."""
    n_props = draw(st.integers(1, 3))
    props = PROPS[:n_props]
    k = draw(st.integers(0, 2))
    counters = COUNTERS[:k]
    exclusive = draw(st.booleans())
    n_states = draw(st.integers(1, 4))
    states = [f"s{i}" for i in range(n_states)]
    targets = [*states, "win", "lose"]
    transitions = []
    for s in states:
        earlier: list[ir.Guard] = []
        for _ in range(draw(st.integers(0, 3))):
            g = draw(guards(props, counters))
            guard = ir.GAnd((g, ir.GNot(ir.GOr(tuple(earlier), L), L)), L) if earlier else g
            earlier.append(g)
            transitions.append(_rule(draw, s, targets, guard, counters))
        transitions.append(_rule(draw, s, targets, None, counters))
    decls = [ir.StateDecl(s, "normal", L) for s in states]
    decls += [ir.StateDecl("win", "accept", L), ir.StateDecl("lose", "reject", L)]
    return ir.Spec(
        file="<gen>", name="gen", horizon=None, start="s0", exclusive=exclusive,
        propositions=tuple(ir.PropositionDecl(p, L) for p in props),
        counters=tuple(ir.CounterDecl(c, draw(st.integers(0, 2)), L) for c in counters),
        features=(), states=tuple(decls), transitions=tuple(transitions), settings=(), loc=L,
    )


def _rule(draw, src, targets, guard, counters):
    ups = tuple(ir.Update(c, draw(st.integers(-2, 2)), L) for c in counters
                if draw(st.booleans()))
    reward = ir.TNum(float(draw(st.integers(-3, 3))), L) if draw(st.booleans()) else None
    return ir.Transition(src, draw(st.sampled_from(targets)), guard, ups, reward, L, L, L)


@pytest.mark.slow
@settings(max_examples=150, deadline=None)
@given(spec=specs(), trace=st.lists(st.integers(0, 10**6), max_size=25))
def test_machine_agrees_with_interpreter(spec, trace):
    diags = check(spec)
    errors = [d for d in diags if d.severity == "error"]
    if errors:  # e.g. no accepting state reachable: the compiler must refuse, not guess
        assert all(d.code == "no-accept-reachable" for d in errors), errors
        return
    m = cra_lang.compile(spec)
    interp = Interpreter(spec)
    labels = [i % m.num_labels for i in trace]
    u, c = m.initial()
    iu, ic = interp.initial()
    for lab in labels:
        props = m.alphabet.label(lab)
        u, c, r = m.step(u, c, lab)
        iu, ic, ir_ = interp.step(iu, ic, props)
        assert m.states[u] == iu
        assert dict(zip(m.counters, c, strict=True)) == ic
        assert r == ir_
        # the batched step agrees with the scalar step from the same configuration
    # batched: every prefix configuration at once
    if labels:
        states, counters = [m.start], [m.initial()[1]]
        u, c = m.initial()
        for lab in labels[:-1]:
            u, c, _ = m.step(u, c, lab)
            states.append(u)
            counters.append(c)
        lab = labels[-1]
        ns, nc, rr, term = m.step_batch(np.array(states), np.array(counters).reshape(
            len(states), -1), lab)
        for i, (s0, c0) in enumerate(zip(states, counters, strict=True)):
            s1, c1, r1 = m.step(s0, c0, lab)
            assert ns[i] == s1 and tuple(nc[i]) == c1 and rr[i] == r1
            assert term[i] == m.terminal[s1]


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(spec=specs())
def test_printed_spec_reparses_to_the_same_machine(spec):
    if any(d.severity == "error" for d in check(spec)):
        return
    m1 = cra_lang.compile(spec)
    m2 = cra_lang.compile(parse(format_spec(spec), "<printed>"))
    assert np.array_equal(m1.next_state, m2.next_state)
    assert np.array_equal(m1.delta, m2.delta)
    r1 = np.array([r.constant for r in m1.rewards])[m1.reward_id]
    r2 = np.array([r.constant for r in m2.rewards])[m2.reward_id]
    assert np.array_equal(r1, r2)


def test_anbcn_trace_from_the_thesis():
    m = cra_lang.load_machine("specs/letterworld/anbcn.cra")
    labs = [m.alphabet.parse_token(t) for t in "A A B C C -".split()]
    out = m.run(labs)
    assert [m.states[u] for u, _, _ in out] == ["u0", "u0", "u1", "u1", "u1", "done"]
    assert [c for _, c, _ in out] == [(1,), (2,), (2,), (1,), (0,), (0,)]
    assert [r for _, _, r in out] == [0, 0, 0, 0, 0, 1]
    # an A while paying back fails the task; a B before any A fails too
    assert m.states[m.run([m.alphabet.parse_token(t) for t in "A A B C A".split()])[-1][0]] \
        == "fail"
    assert m.states[m.run([m.alphabet.parse_token("B")])[-1][0]] == "fail"


def test_terminal_states_absorb():
    m = cra_lang.load_machine("specs/letterworld/anbcn.cra")
    done = m.state_index("done")
    for lab in range(m.num_labels):
        assert m.step(done, (3,), lab) == (done, (3,), 0.0)


def test_reward_terms_are_vectorised():
    text = """machine t
propositions near
features agent[2] in [0, 10], goal[2] in [0, 10]
states s
start s
accept done
s -> done on near reward 100
s -> s otherwise reward -dist(agent, goal)
"""
    m = cra_lang.compile(cra_lang.load(text))
    f = {"agent": np.array([0.0, 0.0]), "goal": np.array([3.0, 4.0])}
    assert m.step(0, (), m.label_index(()), f)[2] == -5.0
    _, _, r, term = m.step_batch(np.array([0, 0]), np.zeros((2, 0)), m.label_index(()), f)
    assert list(r) == [-5.0, -5.0] and not term.any()
    # batched ground transitions: features with a leading axis, one label per row
    fb = {"agent": np.zeros((2, 2)), "goal": np.array([[3.0, 4.0], [6.0, 8.0]])}
    labels = np.array([m.label_index(()), m.label_index(["near"])])
    _, _, r, term = m.step_batch(np.array([0, 0]), np.zeros((2, 0)), labels, fb)
    assert list(r) == [-5.0, 100.0] and list(term) == [False, True]
    low = min(rw.low for rw in m.rewards)
    assert low <= -10 * np.sqrt(2) + 1e-9
