"""Complexity: emitted Python behaves like the machine; McCabe and radon grow with H for the RM."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from cra_lang.analysis.complexity import cra_complexity, mccabe, rm_complexity
from cra_lang.analysis.emulating_rm import emulate
from cra_lang.emit.python import machine_to_python

from .helpers import ANBCN, DENSE, MAIL, SPECS, machine


def _load_module(tmp_path, name, source):
    path = tmp_path / f"{name}.py"
    path.write_text(source)
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)  # our own generated code, not user text
    return mod


@pytest.mark.parametrize("path", SPECS, ids=lambda p: p.stem)
def test_emitted_python_steps_like_the_machine(path, tmp_path):
    m = machine(path)
    mod = _load_module(tmp_path, f"m_{path.stem}", machine_to_python(m))
    rng = np.random.default_rng(1)
    for _ in range(40):
        u, c = m.initial()
        state, counters = mod.START, mod.INITIAL_COUNTERS
        assert state == m.states[u] and counters == c
        for _ in range(60):
            lab = int(rng.integers(m.num_labels))
            f = {n: rng.uniform(lo, hi, size=d) if d else rng.uniform(lo, hi)
                 for n, (d, lo, hi) in m.features.items()}
            u, c, r = m.step(u, c, lab, f)
            state, counters, r2 = mod.step(state, counters, m.alphabet.label(lab), f)
            assert (state, counters) == (m.states[u], c)
            assert r2 == pytest.approx(r)
            if m.terminal[u]:
                assert state in mod.TERMINAL
                break


def test_emitted_python_of_the_emulating_rm_steps_like_it(tmp_path):
    emu = emulate(machine(MAIL), 12).machine(rules=True)
    mod = _load_module(tmp_path, "emu", machine_to_python(emu))
    rng = np.random.default_rng(2)
    for _ in range(30):
        v, state = emu.start, mod.START
        for _ in range(12):
            lab = int(rng.integers(emu.num_labels))
            v, _, r = emu.step(v, (), lab)
            state, _, r2 = mod.step(state, (), emu.alphabet.label(lab))
            assert state == emu.states[v] and r2 == r


def test_mccabe_uses_networkx_components():
    assert mccabe(3, [(0, 1), (1, 2), (2, 0)]) == 3 - 3 + 2
    assert mccabe(4, [(0, 1), (2, 3)]) == 2 - 4 + 4


def test_rm_graph_is_one_component():
    import networkx as nx

    rm = emulate(machine(ANBCN), 10)
    m = rm.machine(rules=True)
    g = nx.MultiDiGraph([(r.source, r.target) for r in m.rules])
    g.add_nodes_from(range(rm.num_states))
    assert nx.number_weakly_connected_components(g) == 1
    assert rm_complexity(rm, code=False).mccabe == mccabe(rm.num_states,
                                                          [(r.source, r.target) for r in m.rules])


def test_cra_complexity_is_flat_in_the_horizon_and_the_rm_grows():
    m = machine(MAIL)
    cra = cra_complexity(m)
    small, big = rm_complexity(emulate(m, 10)), rm_complexity(emulate(m, 20))
    assert cra.transitions == 3 * 4 * 10 and cra.rules == 14
    assert small.states < big.states and small.cyclomatic < big.cyclomatic
    assert cra.cyclomatic < small.cyclomatic
    assert big.transitions == (big.states - int(emulate(m, 20).terminal.sum())) * 10


def test_rm_code_is_skipped_when_too_large():
    assert rm_complexity(emulate(machine(DENSE), 30), max_code_rules=5).cyclomatic is None
