"""Every registered tabular algorithm must learn the corridor task, not merely run."""

from __future__ import annotations

import numpy as np
import pytest

from cra_lang.experiments.config import ExperimentConfig
from cra_lang.experiments.run import train_run
from cra_lang.rl.presets import TabularHyper
from cra_lang.rl.registry import TABULAR, get_algorithm, names
from cra_lang.rl.shaping import MissingAnalysis
from tests.rl.tabular.corridor import ENV_ID, SPEC

HYPER = TabularHyper(gamma=0.9, lr=0.5, eps_start=0.3, eps_end=0.3, eps_decay_fraction=0.0)


def config(algo: str, steps: int = 3000, **kw) -> ExperimentConfig:
    return ExperimentConfig("corridor.cra", SPEC, ENV_ID, (algo,), "test",
                            {algo: HYPER.to_dict() | kw}, steps, 1, eval_every=500,
                            eval_episodes=4)


@pytest.mark.parametrize("algo", sorted(names(TABULAR)))
def test_algorithm_learns_corridor(algo):
    try:
        curve = train_run(config(algo), algo, seed=3)
    except MissingAnalysis as err:
        pytest.skip(str(err))
    assert curve["success"][0] < 1.0 or curve["eval_length"][0] > 6  # not solved by luck
    assert curve["final_success"] == 1.0
    assert curve["eval_success_length"][-1] == 6  # the shortest a-then-g path
    assert curve["steps_to_solve"] is not None


def test_counterfactual_updates_every_seen_configuration():
    curve = train_run(config("cql"), "cql", seed=1)
    ql = train_run(config("ql"), "ql", seed=1)
    assert ql["agent"]["updates"] == 3000
    # u0, u1 and the terminal(s): more than one update per step once u1 has been seen
    assert curve["agent"]["updates"] > 1.5 * 3000


def test_deep_names_say_what_they_are():
    assert get_algorithm("dqn").family == "deep"  # trained by cra_lang.rl.deep, not a factory
    assert get_algorithm("sac").family == "deep"
    with pytest.raises(KeyError, match="unknown algorithm"):
        get_algorithm("sarsa")


def test_greedy_evaluation_does_not_change_the_learner():
    from cra_lang.experiments.run import load_task, make_env
    from cra_lang.rl.evaluation import evaluate

    task = load_task(SPEC, "corridor.cra")
    env = make_env(ENV_ID, {})
    agent = get_algorithm("cql").factory(task, env, HYPER, np.random.default_rng(0), 100)
    before = agent.q.data.copy(), len(agent.configs)
    evaluate(agent, task, make_env(ENV_ID, {}), range(3))
    assert np.array_equal(before[0], agent.q.data) and before[1] == len(agent.configs)
