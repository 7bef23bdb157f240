"""BatchedRows (rl/deep/rows.py): which of an env step's rows come from its real configuration."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("torch")

from cra_lang import load_machine
from cra_lang.machine.counterfactual import ReachableConfigurations
from cra_lang.rl.deep.rows import BatchedRows
from cra_lang.rl.registry import deep_variant

SPEC = """
machine two
horizon 6
propositions a
counters n = 2
states p, q
start p
accept done
p -> q on a
p -> p otherwise
q -> p on a and n != 0 do n -= 1
q -> done on a and n == 0 reward 1
q -> q otherwise
"""


@pytest.mark.parametrize("algo", ["cdqn", "crm-dqn", "dqn"])
def test_exactly_the_real_configuration_is_marked(algo: str) -> None:
    m = load_machine(SPEC)
    gen = BatchedRows(deep_variant(algo), m, ReachableConfigurations(m), ("a",), 0.99, 1.0,
                      mark_real=True)
    u = np.array([m.state_index("p"), m.state_index("q"), m.state_index("q")])
    c = np.array([[2], [2], [1]])
    rows = gen(u, c, gen.label_of(np.array([0, 1, 0])), None)
    assert rows.real.shape == rows.src_u.shape
    assert rows.real.sum(axis=1).tolist() == [1, 1, 1]  # one row per env: its own
    hit = rows.real.argmax(axis=1)
    assert (rows.src_u[np.arange(3), hit] == u).all()
    assert (rows.src_c[np.arange(3), hit] == c).all()
