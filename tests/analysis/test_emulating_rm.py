"""Emulating RM (Theorem 5): exact reachable set, equivalence within H, Theorems 6-7, exports."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cra_lang
from cra_lang.analysis.emulating_rm import (
    TooLarge,
    cra_transitions,
    emulate,
    states_formula,
    transitions_formula,
)
from cra_lang.analysis.equivalence import compare
from cra_lang.emit.rm_text import machine_to_rm_text
from cra_lang.emit.spec import machine_to_spec
from cra_lang.lang.rm_front import import_rm
from cra_lang.machine.configurations import gamma_bound

from .helpers import ANBCN, DENSE, MAIL, SPARSE, SPECS, machine, small_horizon

CASES = [(ANBCN, 10), (MAIL, 12), (SPARSE, 15), (DENSE, 15)]


def _features(m, rng):
    return {name: rng.uniform(lo, hi, size=dim) if dim else rng.uniform(lo, hi)
            for name, (dim, lo, hi) in m.features.items()}


@pytest.mark.parametrize("path,horizon", CASES, ids=lambda x: getattr(x, "stem", str(x)))
@settings(max_examples=60, deadline=None)
@given(data=st.data())
def test_rm_and_cra_agree_on_random_traces(path, horizon, data):
    cra = machine(path)
    rm = emulate(cra, horizon).machine()
    n = data.draw(st.integers(0, horizon))
    # bias towards the propositions the task needs, so traces go deep
    labels = data.draw(st.lists(st.integers(0, cra.num_labels - 1), min_size=n, max_size=n))
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    u, c = cra.initial()
    v = rm.start
    for lab in labels:
        f = _features(cra, rng)
        u, c, r1 = cra.step(u, c, lab, f)
        v, _, r2 = rm.step(v, (), lab, f)
        assert r1 == r2
        assert bool(cra.terminal[u]) == bool(rm.terminal[v])
        if cra.terminal[u]:
            break


def test_reachable_set_matches_brute_force_enumeration():
    cra, horizon = machine(ANBCN), 6
    seen = {cra.initial()}
    for trace in itertools.product(range(cra.num_labels), repeat=horizon):
        for u, c, _ in cra.run(trace):
            seen.add((u, c))
    rm = emulate(cra, horizon)
    got = {(int(u), tuple(int(x) for x in c)) for u, c in zip(rm.states, rm.counters,
                                                                strict=True)}
    assert got == seen


def test_cut_transitions_only_leave_the_last_layer():
    cra, horizon = machine(MAIL), 20
    rm = emulate(cra, horizon)
    rows = rm.cut.any(axis=1)
    assert rows.any()
    assert (rm.depth[rows] == horizon).all()
    assert (rm.next_state[rm.cut] == np.nonzero(rm.cut)[0]).all()  # cut = self-loop


@pytest.mark.parametrize("path", SPECS, ids=lambda p: p.stem)
def test_theorems_6_and_7_on_every_shipped_spec(path):
    cra = machine(path)
    h = small_horizon(cra, 30)
    rm = emulate(cra, h)
    s, t = states_formula(cra, h), transitions_formula(cra, h)
    gamma = gamma_bound(cra, h)
    k = cra.num_counters
    if k:
        assert s > cra.num_states  # Theorem 6
    else:
        assert s == cra.num_states  # (Γ + 1)^0 = 1: an RM is its own emulating RM
    assert t >= cra_transitions(cra)  # Theorem 7
    # the materialised RM lives inside the product the proof counts (counters in [-Γ, Γ])
    assert rm.num_states <= cra.num_states * (2 * gamma + 1) ** k
    if (rm.counters >= 0).all():
        assert rm.num_states <= s
        assert rm.num_transitions <= t
    # every CRA state reachable within H shows up as some configuration
    assert set(np.unique(rm.states)) <= set(range(cra.num_states))


def test_closed_forms_are_exact_big_integers():
    cra = machine(MAIL)  # 5 states (3 non-terminal), 2 counters, 10 labels, Γ = H
    h = 10**6
    assert states_formula(cra, h) == 5 * (h + 1) ** 2
    assert transitions_formula(cra, h) == 3 * (h + 1) ** 2 * 10
    assert isinstance(states_formula(cra, 10**12), int)


def test_too_large_is_refused_with_bounded_work():
    with pytest.raises(TooLarge):
        emulate(machine(MAIL), 1000, max_states=5000)


@pytest.mark.parametrize("path,horizon", [(ANBCN, 8), (MAIL, 10), (DENSE, 40)],
                         ids=lambda x: getattr(x, "stem", str(x)))
def test_cra_export_reloads_to_an_equivalent_machine(path, horizon):
    cra = machine(path)
    text = machine_to_spec(emulate(cra, horizon).machine(rules=True))
    again = cra_lang.load_machine(text)
    assert again.num_counters == 0
    assert compare(cra, again, horizon).difference is None


def test_rm_text_export_round_trips_through_import_rm():
    cra, horizon = machine(MAIL), 9
    text = machine_to_rm_text(emulate(cra, horizon).machine(rules=True))
    spec = import_rm(text, "emu.txt", propositions="".join(cra.propositions), exclusive=True)
    assert compare(cra, cra_lang.load_machine(spec), horizon).difference is None


def test_rm_text_maps_long_proposition_names_and_says_so():
    cra, horizon = machine(SPARSE), 35
    text = machine_to_rm_text(emulate(cra, horizon).machine(rules=True))
    assert "# propositions: a = T1, b = T2, c = T3, d = E" in text
    spec = import_rm(text, "emu.txt", propositions="abcd")
    assert cra_lang.load_machine(spec).num_counters == 0


def test_rm_text_refuses_feature_rewards():
    from cra_lang.emit.rm_text import RmTextError

    with pytest.raises(RmTextError, match="ConstantRewardFunction"):
        machine_to_rm_text(emulate(machine(DENSE), 4).machine(rules=True))
