"""LabelledGym: any gymnasium env labelled by a user's function, checked every step."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import cra_lang.envs  # noqa: F401  (registers LabelledGym-v0)
from cra_lang.envs.labelling import (
    ENV_ID,
    LabelledGym,
    Labelling,
    LabellingError,
    import_reference,
    resolve_labelling,
)
from cra_lang.rl.product import CRAEnv

SPEC = """
machine corner
horizon 50
propositions corner exclusive
counters n = 2
states u0
start u0
accept done
u0 -> u0 on corner and n != 0 do n -= 1
u0 -> done on corner and n == 0 reward 1
u0 -> u0 otherwise
"""


def corner(obs, action, next_obs, info) -> set[str]:
    """FrozenLake's top-left corner, entered from elsewhere."""
    return {"corner"} if int(next_obs) == 0 and int(obs) != 0 else set()


def wrong(obs, action, next_obs, info) -> set[str]:
    return {"corner", "nowhere"}


def frozen(labels, **kw) -> LabelledGym:
    return LabelledGym("FrozenLake-v1", labels, env_kwargs={"is_slippery": False}, **kw)


def test_labels_follow_the_function_on_every_step() -> None:
    env = frozen(corner, propositions=["corner"])
    obs, info = env.reset(seed=0)
    assert info["labels"] == frozenset() and env.label() == frozenset()
    seen = []
    for action in (1, 3, 1, 3):  # down, up, down, up: leaves and re-enters cell 0 twice
        nxt, _, _, _, info = env.step(action)
        seen.append(info["labels"])
        assert info["labels"] == frozenset(corner(obs, action, nxt, info))
        obs = nxt
    assert seen == [frozenset(), {"corner"}, frozenset(), {"corner"}]
    assert env.observation_space == gym.make("FrozenLake-v1").observation_space
    assert env.max_steps == 100  # FrozenLake's registered limit


def test_product_with_a_spec_counts_the_corner_visits() -> None:
    import cra_lang

    env = CRAEnv(frozen(corner, propositions=["corner"], exclusive=True),
                 cra_lang.load_machine(SPEC))
    env.reset(seed=0)
    rewards = [env.step(a)[1:3] for a in (1, 3, 1, 3, 1, 3)]
    assert [r for r, _ in rewards] == [0, 0, 0, 0, 0, 1.0]
    assert rewards[-1][1] is True  # third entry: the machine accepts


def test_an_undeclared_proposition_names_the_step() -> None:
    env = frozen(wrong, propositions=["corner"])
    env.reset(seed=0)
    with pytest.raises(LabellingError, match=r"undeclared proposition\(s\) nowhere at step 1"):
        env.step(0)


def test_two_propositions_under_exclusive_are_refused() -> None:
    env = frozen(lambda *a: {"a", "b"}, propositions=["a", "b"], exclusive=True)
    env.reset(seed=0)
    with pytest.raises(LabellingError, match="declared exclusive"):
        env.step(0)


def test_a_raising_function_is_one_line_with_the_step() -> None:
    def boom(*a):
        raise KeyError("x")

    env = frozen(boom, propositions=["a"])
    env.reset(seed=0)
    with pytest.raises(LabellingError, match="labelling function raised KeyError at step 1"):
        env.step(0)


def test_a_non_set_result_is_refused() -> None:
    env = frozen(lambda *a: "corner", propositions=["corner"])
    env.reset(seed=0)
    with pytest.raises(LabellingError, match="must return a set"):
        env.step(0)


def _feats(obs, action, next_obs, info):
    return {"pos": [float(next_obs) / 15.0, 0.5]}


def test_features_are_checked_for_shape_and_range() -> None:
    lab = Labelling(labels=corner, propositions=("corner",), features=_feats,
                    feature_spec={"pos": (2, 0.0, 1.0)})
    env = frozen(lab)
    _, info = env.reset(seed=0)
    np.testing.assert_allclose(info["features"]["pos"], [0.0, 0.5])
    _, _, _, _, info = env.step(1)
    np.testing.assert_allclose(info["features"]["pos"], [4 / 15, 0.5])
    bad_shape = Labelling(labels=corner, propositions=("corner",), features=_feats,
                          feature_spec={"pos": (3, 0.0, 1.0)})
    with pytest.raises(LabellingError, match=r"feature 'pos' at step 0 has shape \(2,\)"):
        frozen(bad_shape).reset(seed=0)
    out_of_range = Labelling(labels=corner, propositions=("corner",), features=_feats,
                             feature_spec={"pos": (2, 0.0, 0.5)})
    env = frozen(out_of_range)
    env.reset(seed=0)
    env.step(1)  # cell 4: 4/15 is inside
    with pytest.raises(LabellingError, match=r"at step 2 .* outside its declared range"):
        env.step(1)  # cell 8: 8/15 is not


def test_references_import_by_name_and_bad_ones_are_one_line() -> None:
    assert import_reference("tests.envs.test_labelling:corner").__doc__ == corner.__doc__
    for ref, msg in [("nocolon", "not MODULE:FUNCTION"), ("no_such_mod_xyz:f", "cannot import"),
                     ("tests.envs.test_labelling:nothing", "has no attribute")]:
        with pytest.raises(LabellingError, match=msg):
            import_reference(ref)
    with pytest.raises(LabellingError, match="declares no propositions"):
        resolve_labelling(corner, None, None)
    with pytest.raises(LabellingError, match="neither a function"):
        resolve_labelling("tests.envs.test_labelling:SPEC", ["a"], None)


def test_registered_id_rebuilds_from_keyword_arguments() -> None:
    env = gym.make(ENV_ID, env="FrozenLake-v1", labels="tests.envs.test_labelling:corner",
                   propositions=["corner"], env_kwargs={"is_slippery": False},
                   max_steps=7).unwrapped
    assert isinstance(env, LabelledGym) and env.max_steps == 7
    env.reset(seed=0)
    truncated = [env.step(0)[3] for _ in range(7)]
    assert truncated == [False] * 6 + [True]


def test_probe_runs_random_steps_and_surfaces_faults() -> None:
    frozen(corner, propositions=["corner"]).probe(50)
    with pytest.raises(LabellingError):
        frozen(wrong, propositions=["corner"]).probe(50)
