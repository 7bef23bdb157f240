"""RS-CRA's longest-simple-path reading (issue 15): exact against brute force, closed forms."""

from __future__ import annotations

import networkx as nx
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cra_lang
from cra_lang.analysis.config_graph import edge_arrays
from cra_lang.analysis.emulating_rm import emulate
from cra_lang.analysis.potentials import (
    NotADag,
    dag_longest_to,
    rs_cra_longest_potential,
    rs_cra_potential,
)
from cra_lang.analysis.trap_state import trap_state_machine

from .helpers import ANBCN, MAIL, machine

# A counter that goes up and down in the same state: (u0, 0) -> (u0, 1) -> (u0, 0) is a cycle.
UP_DOWN = """
machine updown
horizon 6
propositions A, B, C exclusive
counters n
states u0
start u0
accept done
u0 -> u0 on A do n += 1
u0 -> u0 on B and n != 0 do n -= 1
u0 -> done on C reward 1
u0 -> u0 otherwise
"""


def _brute_force_longest(cra, horizon):
    """Independent: enumerate every simple path to `done` (networkx), shifted weights."""
    trap = trap_state_machine(cra)
    rm = emulate(trap, horizon)
    e = edge_arrays(rm)
    shift = abs(float((-e.weight).min()))
    g = nx.DiGraph()
    g.add_nodes_from(range(rm.num_states))
    for s, t, w in zip(e.source.tolist(), e.target.tolist(), e.weight.tolist(), strict=True):
        g.add_edge(s, t, cost=shift - w)
    goal = [i for i in range(rm.num_states) if trap.accepting[rm.states[i]]]
    best = {}
    for v in range(rm.num_states):
        if v in goal:
            best[v] = 0.0
            continue
        lengths = [nx.path_weight(g, p, "cost") for gl in goal
                   for p in nx.all_simple_paths(g, v, gl)]
        if lengths:
            best[v] = max(lengths)
    return rm, best


@pytest.mark.parametrize("horizon", [4, 7])
def test_longest_potential_on_anbcn_matches_brute_force_enumeration(horizon):
    cra = machine(ANBCN)
    rm, best = _brute_force_longest(cra, horizon)
    pot = rs_cra_longest_potential(cra, horizon)
    phi = pot.phi(rm.states, rm.counters)
    reach = np.array(sorted(best))
    assert np.array_equal(phi[reach], -np.array([best[v] for v in reach]))
    # no path to the goal (the trap, the horizon's unexpanded edge): below every reachable value
    rest = np.setdiff1d(np.arange(rm.num_states), reach)
    assert rest.size and np.all(phi[rest] == phi[reach].min() - 1.0)


def test_closed_form_at_the_declared_horizon():
    """H = 100: (u0, n) pays n..99 A's, B, 99 C's; (u1, n) its n C's (the paying step costs 0)."""
    cra = machine(ANBCN)
    pot = rs_cra_longest_potential(cra, 100)
    n = np.arange(100)
    u0, u1 = cra.state_index("u0"), cra.state_index("u1")
    assert np.array_equal(pot.phi(np.full(100, u0), n[:, None]), -(199.0 - n))
    assert np.array_equal(pot.phi(np.full(99, u1), n[1:, None]), -n[1:].astype(float))
    trap = pot.machine.num_states - 1
    assert pot(trap, (3,)) == -200.0  # lowest finite potential - |ω|
    assert pot(cra.state_index("done"), (0,)) == 0.0
    # the B step from (u0, 1): +197 against Algorithm 8's +1
    assert pot(u1, (1,)) - pot(u0, (1,)) == 197.0
    short = rs_cra_potential(cra, 100)
    assert short(u1, (1,)) - short(u0, (1,)) == 1.0


def test_omega_scales_every_finite_value():
    cra = machine(ANBCN)
    a, b = rs_cra_longest_potential(cra, 10), rs_cra_longest_potential(cra, 10, omega=0.01)
    assert np.allclose(b.values, 0.01 * a.values) and np.allclose(b.fallback, 0.01 * a.fallback)


def test_the_horizon_sets_the_scale():
    cra = machine(ANBCN)
    u0 = cra.state_index("u0")
    starts = [rs_cra_longest_potential(cra, h)(u0, (0,)) for h in (10, 20, 40)]
    assert starts == [-(2 * h - 1.0) for h in (10, 20, 40)]


def test_mail_coffee_is_a_dag_once_self_loops_go():
    pot = rs_cra_longest_potential(machine(MAIL), 20)
    assert np.isfinite(pot.values).all() and pot.values.max() == 0.0


def test_a_cycle_other_than_a_self_loop_is_refused():
    with pytest.raises(NotADag, match="not a self-loop"):
        rs_cra_longest_potential(cra_lang.load_machine(UP_DOWN), 6)


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 9), st.lists(st.tuples(st.integers(0, 8), st.integers(0, 8),
                                              st.integers(0, 5)), max_size=30))
def test_dag_pass_equals_networkx_on_random_dags(n, raw):
    edges = {(min(a % n, b % n), max(a % n, b % n)): float(w) for a, b, w in raw
             if a % n != b % n}  # i -> j only for i < j: a DAG
    src = np.array([s for s, _ in edges], dtype=np.int64)
    dst = np.array([t for _, t in edges], dtype=np.int64)
    w = np.array(list(edges.values()), dtype=np.float64)
    got = dag_longest_to(n, src, dst, w, np.array([n - 1]))
    g = nx.DiGraph()
    g.add_nodes_from(range(n))
    g.add_weighted_edges_from((s, t, c) for (s, t), c in edges.items())
    for v in range(n):
        paths = list(nx.all_simple_paths(g, v, n - 1)) if v != n - 1 else [[v]]
        want = max((nx.path_weight(g, p, "weight") for p in paths), default=-np.inf)
        assert got[v] == want
