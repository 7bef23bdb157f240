"""ConfigurationIndex against a dict, and reachable() against a plain Python BFS."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cra_lang
from cra_lang.machine.configurations import ConfigurationIndex, gamma_bound, reachable

ANBCN = "specs/letterworld/anbcn.cra"
MAIL = "specs/officeworld/mail_coffee.cra"


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(batches=st.lists(st.lists(st.tuples(st.integers(0, 4), st.integers(-5, 5),
                                           st.integers(-5, 5)), max_size=30), max_size=8))
def test_index_matches_a_dict(batches):
    m = cra_lang.load_machine(MAIL)  # 5 states, 2 counters
    idx = ConfigurationIndex(m)
    ref: dict[tuple[int, int, int], int] = {}
    for batch in batches:
        if not batch:
            continue
        arr = np.array(batch, dtype=np.int64)
        ids = idx.add(arr[:, 0], arr[:, 1:])
        for row, i in zip(batch, ids, strict=True):
            ref.setdefault(row, len(ref))
            assert ref[row] == i
    assert len(idx) == len(ref)
    for row, i in ref.items():
        assert idx.states[i] == row[0] and tuple(idx.counters[i]) == row[1:]
    probe = np.array([[0, 99, 99]])
    assert idx.lookup(probe[:, 0], probe[:, 1:])[0] == -1


def _python_bfs(m, horizon):
    start = m.initial()
    seen = {start}
    frontier = [start]
    for _ in range(horizon):
        nxt = []
        for u, c in frontier:
            if m.terminal[u]:
                continue
            for lab in range(m.num_labels):
                v = m.step(u, c, lab)[:2]
                if v not in seen:
                    seen.add(v)
                    nxt.append(v)
        frontier = nxt
    return seen


def test_reachable_matches_python_bfs():
    for spec, h in ((ANBCN, 12), (MAIL, 9), ("specs/officeworld/rm_t3_coffee_mail.cra", 5)):
        m = cra_lang.load_machine(spec)
        r = reachable(m, h)
        got = {(int(u), tuple(int(x) for x in c)) for u, c in zip(r.states, r.counters,
                                                                   strict=True)}
        assert got == _python_bfs(m, h)
        assert len(got) == len(r)
        ids = r.index.lookup(r.states, r.counters)
        assert np.array_equal(ids, np.arange(len(r)))
        assert r.depth[0] == 0 and np.all(np.diff(r.depth) >= 0)


def test_sparse_fallback_agrees(monkeypatch):
    import cra_lang.machine.configurations as conf

    m = cra_lang.load_machine(MAIL)
    dense = reachable(m, 15)
    monkeypatch.setattr(conf, "DENSE_VISITED_LIMIT", 0)
    sparse = conf.reachable(m, 15)
    a = set(zip(dense.states.tolist(), map(tuple, dense.counters.tolist()), strict=True))
    b = set(zip(sparse.states.tolist(), map(tuple, sparse.counters.tolist()), strict=True))
    assert a == b


def test_gamma_bound():
    m = cra_lang.load_machine(ANBCN)
    assert gamma_bound(m, 100) == 100
    puck = cra_lang.load_machine("specs/puckworld/t1t2t3_sparse.cra")
    assert gamma_bound(puck, 100) == int(puck.initial_counters.max()) + 100
