"""The LabelledEnv contract, checked on every registered environment."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import cra_lang.envs
from cra_lang.envs import ENV_IDS, LabelledEnv

IDS = sorted(ENV_IDS)


def _rollout(env: gym.Env, seed: int, steps: int) -> list[tuple]:
    """Observations and labels of a random rollout whose actions are seeded too."""
    obs, info = env.reset(seed=seed)
    env.action_space.seed(seed)
    trace = [(np.asarray(obs).tolist(), info["labels"])]
    for _ in range(steps):
        obs, _, terminated, truncated, info = env.step(env.action_space.sample())
        trace.append((np.asarray(obs).tolist(), info["labels"]))
        if terminated or truncated:
            break
    return trace


def test_import_registers_every_env() -> None:
    assert set(ENV_IDS) <= set(gym.registry)
    assert cra_lang.envs.LabelledEnv is LabelledEnv


@pytest.mark.parametrize("env_id", IDS)
def test_check_env(env_id: str) -> None:
    env = gym.make(env_id)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env.unwrapped)


@pytest.mark.parametrize("env_id", IDS)
def test_no_time_limit_wrapper(env_id: str) -> None:
    """The envs truncate themselves, so a registered TimeLimit would double up."""
    env = gym.make(env_id)
    assert env.spec is not None and env.spec.max_episode_steps is None


@pytest.mark.parametrize("env_id", IDS)
def test_class_attributes(env_id: str) -> None:
    env = gym.make(env_id).unwrapped
    assert isinstance(env, LabelledEnv)
    assert isinstance(env.propositions, tuple) and env.propositions
    assert all(isinstance(p, str) for p in env.propositions)
    assert len(set(env.propositions)) == len(env.propositions)
    assert isinstance(env.exclusive, bool)
    for name, (dim, low, high) in env.features.items():
        assert isinstance(name, str)
        assert dim is None or (isinstance(dim, int) and dim > 0)
        assert low < high
    if isinstance(env.observation_space, gym.spaces.Discrete):
        assert env.num_states == env.observation_space.n
        assert env.action_space == gym.spaces.Discrete(4)


@pytest.mark.parametrize("env_id", IDS)
def test_info_labels_and_features(env_id: str) -> None:
    env = gym.make(env_id).unwrapped
    _, info = env.reset(seed=3)
    assert info["labels"] == frozenset() and env.label() == frozenset()
    assert ("features" in info) == bool(env.features)
    env.action_space.seed(3)
    for _ in range(300):
        _, reward, terminated, _, info = env.step(env.action_space.sample())
        labels = info["labels"]
        assert isinstance(labels, frozenset)
        assert labels <= set(env.propositions)
        assert env.label() == labels
        if env.exclusive:
            assert len(labels) <= 1
        assert reward == 0.0 and not terminated
        if env.features:
            assert set(info["features"]) == set(env.features)
            for name, (dim, low, high) in env.features.items():
                value = info["features"][name]
                assert value.dtype == np.float64
                assert value.shape == (() if dim is None else (dim,))
                assert np.all(value >= low) and np.all(value <= high)


@pytest.mark.parametrize("env_id", IDS)
def test_seed_reproduces_episode(env_id: str) -> None:
    a = _rollout(gym.make(env_id), seed=11, steps=200)
    b = _rollout(gym.make(env_id), seed=11, steps=200)
    assert a == b


@pytest.mark.parametrize("env_id", IDS)
def test_truncates_at_max_steps(env_id: str) -> None:
    env = gym.make(env_id, max_steps=7)
    env.reset(seed=0)
    flags = [env.step(0)[3] for _ in range(7)]
    assert flags == [False] * 6 + [True]
