"""Continuing tasks (no accepting state; success by return) in every tabular learner, in both
engines: they must learn the shuttle task, and success must be decided by the return."""

from __future__ import annotations

import numpy as np
import pytest

from cra_lang.api import compile as compile_spec
from cra_lang.api import load
from cra_lang.experiments.config import ExperimentConfig
from cra_lang.experiments.run import train_run
from cra_lang.rl.presets import TabularHyper
from cra_lang.rl.registry import TABULAR, names
from cra_lang.rl.shaping import MissingAnalysis
from cra_lang.rl.tabular.lockstep import train_lockstep
from tests.rl.tabular.corridor import ENV_ID

SHUTTLE = """\
machine shuttle
horizon 30
continuing success >= 2

propositions a, g exclusive
counters laps

states u0, u1
start u0

u0 -> u1 on a
u0 -> u0 otherwise
u1 -> u0 on g do laps += 1 reward 1
u1 -> u1 otherwise
"""
"""Corridor cells 0..4, start 2: a at 0, g at 4.  Two a-then-g laps take 2 + 4 + 4 + 4 = 14
steps of the 30; a random walk rarely manages it, a learnt policy always does."""

HYPER = TabularHyper(gamma=0.9, lr=0.5, eps_start=0.3, eps_end=0.3, eps_decay_fraction=0.0)


def config(algo: str, steps: int = 4000) -> ExperimentConfig:
    return ExperimentConfig("shuttle.cra", SHUTTLE, ENV_ID, (algo,), "test",
                            {algo: HYPER.to_dict()}, steps, 1, eval_every=500, eval_episodes=4)


def test_the_shuttle_spec_is_continuing():
    m = compile_spec(load(SHUTTLE))
    assert m.continuing and m.success_return == 2.0 and not m.accepting.any()
    assert m.succeeded(0, 2.0) and not m.succeeded(0, 1.0)
    assert list(m.succeeded(np.array([0, 1, 0]), np.array([3.0, 1.0, 2.0 - 1e-12]))) == [
        True, False, True]


def _learnt(curve: dict) -> None:
    assert curve["final_success"] == 1.0, curve["success"]
    assert curve["eval_return"][-1] >= 2.0
    assert curve["eval_length"][-1] == 30  # a continuing episode runs to the horizon


QL_RS_IDLES = pytest.mark.xfail(strict=True, reason=(
    "known limitation: QL+RS's automated potential Φ = -V* pays (1-γ)V* per idle step, so on a "
    "horizon-truncated continuing task plain QL+RS settles for one lap (return 1); the "
    "counterfactual and hierarchical +RS variants learn it"))
ALGOS = [pytest.param(a, marks=QL_RS_IDLES) if a == "ql+rs" else a
         for a in sorted(names(TABULAR))]


@pytest.mark.slow
@pytest.mark.parametrize("algo", ALGOS)
def test_every_tabular_algorithm_learns_a_continuing_task(algo):
    try:
        _learnt(train_run(config(algo), algo, seed=3))
    except MissingAnalysis as err:
        pytest.skip(str(err))


@pytest.mark.slow
@pytest.mark.parametrize("algo", ALGOS)
def test_the_lockstep_engine_learns_a_continuing_task(algo):
    for curve in train_lockstep(config(algo), algo, [0, 1]):
        _learnt(curve)


def test_success_is_decided_by_the_return():
    """An evaluation's success is the share of episodes whose return reached 2, whatever the
    state they ended in (ql at step 0: the untrained policy)."""
    curve = train_run(config("ql", 1000), "ql", seed=3)
    for ok, ret in zip(curve["success"], curve["eval_return"], strict=True):
        assert ok <= 1.0 and (ok == 0.0 or ret >= 2.0 * ok - 1e-9)
