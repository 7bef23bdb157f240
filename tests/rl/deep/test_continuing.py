"""Deep learners on a continuing task: success is decided by the return (no accepting state)."""

from __future__ import annotations

import pytest

pytest.importorskip("stable_baselines3")

from cra_lang import load_machine
from cra_lang.rl.deep.train import train_deep
from cra_lang.rl.presets import deep_hyper
from tests.rl.deep import toy

# the toy env's A and B as a continuing task: every A pays 1, B fails; success at 3 A's in 8
SPEC = """
machine press_a
horizon 8
continuing success >= 3
propositions A, B exclusive
counters n
states u0
start u0
reject fail
u0 -> u0   on A do n += 1 reward 1
u0 -> fail on B
u0 -> u0   otherwise
"""


@pytest.mark.slow
@pytest.mark.parametrize("algo", ["cdqn", "cdqn+rs"])
def test_deep_learners_succeed_by_return(algo, tmp_path):
    machine = load_machine(SPEC)
    assert machine.continuing and not machine.accepting.any()
    curve = train_deep(algo, machine, toy.ENV_ID, 1600, 0, tmp_path, deep_hyper("smoke"))
    assert curve.success[-1] >= 0.9, curve
    assert curve.returns[-1] >= 3
