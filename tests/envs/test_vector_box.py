"""Box-observation lanes (cra_lang/envs/vector_box.py): the generic lanes equal the single env
step by step (MiniGrid DoorCycles-Flat through --labels' LabelledGym-v0, and a terminating,
feature-exporting labelled CartPole), frozen lanes after an episode's end, and which env gets
which class."""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
import pytest

import cra_lang.envs  # noqa: F401  (registers the ids)
from cra_lang.envs import Labelling
from cra_lang.envs.vector import label_mask
from cra_lang.envs.vector_box import (
    GenericBoxVectorEnv,
    box_lanes,
    ground_dim,
    supports_box_lanes,
)
from cra_lang.envs.vector_puck import VectorPuckWorld

DOOR = {"env": "DoorCycles-Flat-v0", "labels": "cra_lang.envs.minigrid_tasks:labels",
        "propositions": ["n1", "n2", "n3", "opened", "closed", "goal"], "exclusive": True,
        "env_kwargs": {"max_steps": 25}}
"""What `cra train --env DoorCycles-Flat-v0 --labels ...` hands LabelledGym-v0 (short limit)."""


def cart_labels(obs: Any, action: Any, next_obs: Any, info: Any) -> set[str]:
    x = float(next_obs[0])
    return {"far"} if abs(x) > 1.0 else {"left"} if x < 0 else {"right"}


def cart_features(obs: Any, action: Any, next_obs: Any, info: Any) -> dict[str, Any]:
    return {"x": float(next_obs[0]), "pole": [float(next_obs[2]), float(next_obs[3])]}


CART = {"env": "CartPole-v1", "labels": Labelling(
    labels=cart_labels, propositions=("left", "right", "far"), exclusive=True,
    features=cart_features, feature_spec={"x": (None, -5.0, 5.0), "pole": (2, -50.0, 50.0)})}
"""CartPole-v1 labelled by the side of its cart: terminates often under random actions."""


def lockstep_with_singles(kwargs: dict[str, Any], seeds: list[int], steps: int) -> int:
    """Step lanes and single envs on the same random actions; return the episode ends seen."""
    lanes = box_lanes("LabelledGym-v0", kwargs, len(seeds))
    singles = [gym.make("LabelledGym-v0", **kwargs) for _ in seeds]
    obs = lanes.reset(seeds=seeds)
    for env, seed, row in zip(singles, seeds, obs, strict=True):
        np.testing.assert_array_equal(env.reset(seed=seed)[0].ravel(), row)
    rng = np.random.default_rng(3)
    ends = 0
    for _ in range(steps):
        actions = rng.integers(0, lanes.n_actions, len(seeds))
        obs, masks, term, trunc = lanes.step(actions)
        feats = lanes.features()
        for i, env in enumerate(singles):
            o, _, te, tr, info = env.step(int(actions[i]))
            np.testing.assert_array_equal(np.asarray(o, np.float32).ravel(), obs[i])
            assert masks[i] == label_mask(info["labels"], lanes.propositions)
            assert (term[i], trunc[i]) == (te, tr)
            for name, value in info.get("features", {}).items():
                np.testing.assert_array_equal(feats[name][i], value)
        done = term | trunc
        ends += int(done.sum())
        if done.any():
            obs = lanes.reset(mask=done)
            for i in np.flatnonzero(done):
                np.testing.assert_array_equal(singles[i].reset()[0].ravel(), obs[i])
    return ends


def test_minigrid_lanes_equal_single_envs_step_by_step() -> None:
    pytest.importorskip("minigrid", reason="needs the minigrid extra")
    assert lockstep_with_singles(DOOR, [0, 1, 7], 80) >= 6  # truncations and resets covered


def test_terminating_env_with_features_equals_single_envs() -> None:
    lanes = box_lanes("LabelledGym-v0", CART, 2)
    lanes.reset(seeds=[0, 1])
    feats = lanes.features()
    assert feats["x"].shape == (2,) and feats["pole"].shape == (2, 2)
    assert lockstep_with_singles(CART, [4, 5], 120) >= 4  # ground terminations


def test_a_finished_lane_is_not_stepped_until_reset() -> None:
    lanes = box_lanes("LabelledGym-v0", CART, 2)
    lanes.reset(seeds=[0, 1])
    assert isinstance(lanes, GenericBoxVectorEnv)
    while True:
        obs, _, term, _ = lanes.step(np.array([0, 1]))
        if term[0]:
            break
    counted = lanes.envs[0].unwrapped._t
    again, masks, term2, trunc2 = lanes.step(np.array([0, 1]))
    np.testing.assert_array_equal(again[0], obs[0])
    assert (masks[0], term2[0], trunc2[0]) == (0, False, False)
    assert lanes.envs[0].unwrapped._t == counted  # the env itself did not move
    fresh = lanes.reset(mask=np.array([True, False]))
    assert not lanes.over[0] and not np.array_equal(fresh[0], obs[0])


def test_which_envs_get_which_lanes() -> None:
    assert isinstance(box_lanes("PuckWorld-v0", {"max_steps": 30}, 2), VectorPuckWorld)
    assert supports_box_lanes("PuckWorld-v0") and supports_box_lanes("LabelledGym-v0", CART)
    assert not supports_box_lanes("OfficeWorld-v0")  # Discrete observations: tabular lanes
    assert not supports_box_lanes("CartPole-v1")  # no labels
    assert not supports_box_lanes("NoSuchEnv-v0")
    assert not supports_box_lanes("LabelledGym-v0", {"env": "CartPole-v1"})  # no labelling
    with pytest.raises(ValueError, match="LabelledEnv"):
        box_lanes("CartPole-v1", None, 2)
    with pytest.raises(ValueError, match="Box observation"):
        box_lanes("OfficeWorld-v0", None, 2)


def test_door_cycles_is_supported_only_when_labelled() -> None:
    pytest.importorskip("minigrid", reason="needs the minigrid extra")
    assert supports_box_lanes("LabelledGym-v0", DOOR)
    assert not supports_box_lanes("DoorCycles-Flat-v0")


def test_ground_dim_is_the_lanes_observation_width() -> None:
    assert ground_dim("PuckWorld-v0") == VectorPuckWorld.obs_dim == 12
    assert ground_dim("LabelledGym-v0", CART) == 4
    assert ground_dim("OfficeWorld-v0") is None


def test_door_cycles_replay_memory_counts_its_154_wide_observations() -> None:
    pytest.importorskip("minigrid", reason="needs the minigrid extra")
    from pathlib import Path
    from types import SimpleNamespace

    from cra_lang.rl.deep.memory import buffer_bytes_per_seed, step_bytes

    assert ground_dim("LabelledGym-v0", DOOR) == 154
    spec = Path(__file__).resolve().parents[2] / "specs" / "minigrid" / "door_cycles.cra"
    config = SimpleNamespace(spec_text=spec.read_text(), spec_path=str(spec),
                             env_id="LabelledGym-v0", env_kwargs=DOOR, steps=1000,
                             hypers={"dqn": {"name": "x"}})
    assert buffer_bytes_per_seed(config, "dqn") == 1000 * step_bytes(1, 154, 1)
