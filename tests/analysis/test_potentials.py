"""Potentials: Algorithm 7's worked number, what RS-CRA computes, the horizon DP, trap states."""

from __future__ import annotations

import numpy as np
import pytest

import cra_lang
from cra_lang.analysis.config_graph import configuration_graph, edge_arrays
from cra_lang.analysis.emulating_rm import emulate
from cra_lang.analysis.potentials import (
    NoGoal,
    emulating_rm_value_potential,
    horizon_path_potential,
    rs_cra_potential,
    value_iteration,
    value_iteration_potential,
)
from cra_lang.analysis.trap_state import trap_state_machine

from .helpers import A3BC3, ANBCN, DENSE, MAIL, NO_GOAL, machine


def test_algorithm_7_reproduces_the_thesis_number():
    rm = cra_lang.load_machine(A3BC3)
    pot = value_iteration_potential(rm, gamma=0.9)
    assert pot(rm.start) == pytest.approx(-(0.9 ** 6))  # Section 6.2.2: V*(u0) ≈ 0.53
    assert round(-pot(rm.start), 2) == 0.53
    assert pot(rm.state_index("fail")) == 0.0
    assert pot(rm.state_index("u6")) == pytest.approx(-1.0)


def test_algorithm_7_on_the_emulating_rm_matches_it_on_the_exported_rm():
    cra = machine(ANBCN)
    emu = emulate(cra, 10)
    a = emulating_rm_value_potential(cra, 10, gamma=0.9, rm=emu)
    b = value_iteration_potential(emu.machine(), gamma=0.9)
    assert np.allclose(a.phi(emu.states, emu.counters), b.values)


def test_value_iteration_refuses_to_diverge():
    ns = np.array([[0]])
    with pytest.raises(ValueError, match="did not converge"):
        value_iteration(ns, np.array([[1.0]]), np.array([False]), gamma=1.0, max_iter=50)


def _steps_to_goal(cra, horizon):
    """Independent: BFS step counts to `done` in the trap-state configuration graph."""
    import networkx as nx

    trap = trap_state_machine(cra)
    rm = emulate(trap, horizon)
    g = configuration_graph(rm).reverse()
    goal = [i for i in range(rm.num_states) if trap.accepting[rm.states[i]]]
    return rm, nx.multi_source_dijkstra_path_length(g, set(goal), weight=lambda *_: 1)


def test_rs_cra_on_sparse_rewards_is_minus_the_non_rewarding_steps_to_the_goal():
    cra, h = machine(ANBCN), 12
    rm, steps = _steps_to_goal(cra, h)
    pot = rs_cra_potential(cra, h)
    for v, d in steps.items():
        if not rm.terminal[v]:
            # 0/1 rewards negated and shifted by 1: every step costs 1 except the paying one
            assert pot(int(rm.states[v]), tuple(rm.counters[v])) == -(d - 1)


def test_rs_cra_equals_the_horizon_dp_with_the_shift_as_step_cost():
    for path, h in ((ANBCN, 12), (MAIL, 10), (DENSE, 35)):
        cra = machine(path)
        a = rs_cra_potential(cra, h)
        e = edge_arrays(emulate(trap_state_machine(cra), h))
        shift = abs(float((-e.weight).min()))
        c = horizon_path_potential(cra, h, step_cost=shift, steps=10 * h)
        assert np.allclose(a.values, c.values), path.stem


def test_horizon_dp_is_the_longest_path_within_the_steps_left():
    cra, h = machine(ANBCN), 8
    c = horizon_path_potential(cra, h)  # κ = 0: the best reward still collectable
    rm = emulate(trap_state_machine(cra), h)
    for v in range(rm.num_states):
        u, cnt, depth = int(rm.states[v]), tuple(rm.counters[v]), int(rm.depth[v])
        if rm.terminal[v] or u == c.machine.state_index("trap"):
            continue
        n = cnt[0]
        need = (n + 2) if u == 0 else (n + 1)  # B, n times C, then the paying step
        if u == 0 and n == 0:
            need = 4  # A B C then done
        expected = 1.0 if need <= h - depth else c.values.min()
        assert c(u, cnt) == expected


def test_potentials_are_vectorised_total_and_zero_on_terminals():
    cra = machine(MAIL)
    pot = rs_cra_potential(cra, 10)
    rng = np.random.default_rng(0)
    states = rng.integers(0, cra.num_states, size=200)
    counters = rng.integers(-3, 40, size=(200, 2))  # many outside the computed set
    vals = pot.phi(states, counters)
    assert vals.shape == (200,) and np.isfinite(vals).all()
    assert (vals[cra.terminal[states]] == 0).all()
    one = [pot(int(s), tuple(int(x) for x in c)) for s, c in zip(states, counters, strict=True)]
    assert np.allclose(vals, one)
    assert pot(cra.state_index("collect"), (10**9, 0)) == pot.fallback[0]


def test_the_trap_has_the_lowest_potential():
    cra = machine(ANBCN)
    for pot in (rs_cra_potential(cra, 10), horizon_path_potential(cra, 10)):
        trap = pot.machine.state_index("trap")
        live = ~pot.machine.terminal[pot.index.states]
        assert pot(trap, (0,)) == pot.values[live].min()
        assert pot(trap, (0,)) < pot(cra.start, (0,))


def test_no_goal_is_reported():
    with pytest.raises(NoGoal):
        rs_cra_potential(machine(DENSE), 5)
    with pytest.raises(Exception, match="accept"):
        cra_lang.load_machine(NO_GOAL)


def test_trap_state_redirects_failures_and_pays_the_penalty():
    cra = machine(ANBCN)
    t = trap_state_machine(cra, penalty=-2.5)
    trap = t.state_index("trap")
    u, c, r = t.step(cra.start, (0,), cra.label_index(["C"]))
    assert (u, c, r) == (trap, (0,), 0.0)
    for lab in range(t.num_labels):
        assert t.step(trap, (0,), lab) == (trap, (0,), -2.5)
    assert not t.terminal[trap]
    # traces that do not fail are unchanged
    trace = [cra.label_index(x) for x in (["A"], ["A"], ["B"], ["C"], ["C"], [])]
    assert t.run(trace) == cra.run(trace)
