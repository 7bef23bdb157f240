"""Every deep algorithm learns a trivial counting task (press A three times, then B) quickly."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

from cra_lang import load_machine
from cra_lang.rl.deep.train import train_deep
from cra_lang.rl.presets import deep_hyper
from cra_lang.rl.registry import DEEP, deep_variant, names
from tests.rl.deep import toy

STEPS = 1600


@pytest.fixture(scope="module")
def machine():
    return load_machine(toy.SPEC)


@pytest.mark.slow
@pytest.mark.parametrize("algo", sorted(n for n in names(DEEP)
                                         if deep_variant(n).learner == "dqn"))
def test_learns_the_counting_task(algo, machine, tmp_path):
    curve = train_deep(algo, machine, toy.ENV_ID, STEPS, 0, tmp_path, deep_hyper("smoke"))
    assert curve.steps[0] == 0 and curve.steps[-1] >= STEPS
    # success needs the counter: the greedy policy must press A exactly three times
    assert curve.success[-1] >= 0.9, curve
    assert np.mean(curve.returns[-2:]) > curve.returns[0]
    assert (tmp_path / "curve.csv").read_text().startswith("step,return,success,progress")


def test_registry_parameters():
    assert deep_variant("cdqn").beta and not deep_variant("crm-dqn").beta
    assert deep_variant("cdqn+rs").shaping and deep_variant("hcra-dqn").hierarchical
    with pytest.raises(ValueError, match="unknown deep algorithm"):
        deep_variant("a2c")
