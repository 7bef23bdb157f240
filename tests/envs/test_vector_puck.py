"""VectorPuckWorld equals PuckWorld-v0 lane by lane, step by step, on random action sequences."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import cra_lang.envs  # noqa: F401  (registers the ids)
from cra_lang.envs.vector import mask_labels
from cra_lang.envs.vector_puck import VectorPuckWorld


def _compare(seeds: list[int], steps: int, max_steps: int, rng: np.random.Generator,
             biased: bool, frame: str = "absolute", **task: float) -> int:
    """Drive the batch and one PuckWorld per lane with the same actions; count label hits."""
    singles = [gym.make("PuckWorld-v0", max_steps=max_steps, observation=frame,
                        **task).unwrapped for _ in seeds]
    vec = VectorPuckWorld(len(seeds), max_steps=max_steps, observation=frame, **task)
    obs = vec.reset(seeds=seeds)
    for i, env in enumerate(singles):
        o, _ = env.reset(seed=seeds[i])
        np.testing.assert_array_equal(obs[i], o)
    hits = 0
    for _ in range(steps):
        p = [0.3, 0.3, 0.1, 0.1, 0.2] if biased else None
        actions = rng.choice(5, size=len(seeds), p=p)
        obs, labels, term, trunc = vec.step(actions)
        feats = vec.features()
        done = trunc | (rng.random(len(seeds)) < 0.01)  # a machine may end episodes too
        for i, env in enumerate(singles):
            o, _, te, tr, info = env.step(int(actions[i]))
            np.testing.assert_array_equal(obs[i], o)
            assert (bool(term[i]), bool(trunc[i])) == (te, tr)
            assert mask_labels(int(labels[i]), vec.propositions) == info["labels"]
            for name, value in info["features"].items():
                np.testing.assert_array_equal(feats[name][i], value)
        hits += int((labels != 0).sum())
        if done.any():
            obs = vec.reset(mask=done)
            for i in np.flatnonzero(done):
                np.testing.assert_array_equal(obs[i], singles[i].reset()[0])
    return hits


@pytest.mark.slow
@pytest.mark.parametrize("biased", [False, True])
def test_equal_to_single_env_step_by_step(biased: bool) -> None:
    rng = np.random.default_rng(7 + biased)
    hits = _compare([0, 1, 2, 3, 11, 1000], steps=600, max_steps=150, rng=rng, biased=biased)
    assert hits > 0  # labels were exercised, not only the empty set


def test_relative_frame_equals_the_single_env_step_by_step() -> None:
    hits = _compare([0, 4, 9], steps=400, max_steps=120, rng=np.random.default_rng(3),
                    biased=True, frame="relative")
    assert hits > 0


def test_relative_frame_is_the_absolute_one_seen_from_the_agent() -> None:
    """Same bodies, same dynamics: only the enemy and target columns move to the agent's frame."""
    absolute, relative = VectorPuckWorld(4), VectorPuckWorld(4, observation="relative")
    seeds = [1, 2, 3, 4]
    a, r = absolute.reset(seeds=seeds), relative.reset(seeds=seeds)
    rng = np.random.default_rng(0)
    for _ in range(200):
        me = a[:, None, 0:2].astype(np.float64)
        want = (a[:, 4:12].reshape(4, 4, 2) - me).reshape(4, 8)
        np.testing.assert_array_equal(r[:, :4], a[:, :4])
        np.testing.assert_allclose(r[:, 4:], want, atol=1e-6)
        actions = rng.integers(0, 5, size=4)
        a, la, _, _ = absolute.step(actions)
        r, lr, _, _ = relative.step(actions)
        np.testing.assert_array_equal(la, lr)  # labels and dynamics do not depend on the frame


def test_unknown_frame_and_bad_step_limits_fail_when_made() -> None:
    with pytest.raises(ValueError, match="observation must be one of absolute, relative"):
        VectorPuckWorld(2, observation="ego")
    for bad in (0, "100", 1.5, True):
        with pytest.raises(ValueError, match="max_steps must be a positive integer"):
            VectorPuckWorld(2, max_steps=bad)


def test_walls_bounce_like_the_single_env() -> None:
    vec = VectorPuckWorld(1)
    single = gym.make("PuckWorld-v0").unwrapped
    vec.reset(seeds=[5])
    single.reset(seed=5)
    for env_set in (lambda **b: vec.set_state(0, **b), single.set_state):
        env_set(agent=[0.01, 0.99], agent_vel=[-0.05, 0.05])
    for a in (3, 0, 3, 0, 4):
        o, _, _, _ = vec.step(np.array([a]))
        np.testing.assert_array_equal(o[0], single.step(a)[0])


def test_bad_actions_and_seeds_are_refused() -> None:
    vec = VectorPuckWorld(2)
    with pytest.raises(ValueError):
        vec.step(np.array([0, 5]))
    with pytest.raises(ValueError):
        vec.reset(seeds=[1])


@pytest.mark.parametrize("task", [{"enemy_speed": 0.0}, {"enemy_speed": 0.001},
                                  {"target_speed": 0.0}, {"target_speed": 0.5},
                                  {"track_radius": 0.15}, {"target_velocity": True}])
def test_task_variants_equal_the_single_env_step_by_step(task: dict) -> None:
    """The barrier study's arguments (issue 29) move the batch and the single env alike."""
    hits = _compare([0, 5, 8], steps=250, max_steps=100, rng=np.random.default_rng(1),
                    biased=True, **task)
    assert hits > 0


def test_task_variants_do_what_they_say() -> None:
    still = VectorPuckWorld(3, enemy_speed=0.0, target_speed=0.0)
    still.reset(seeds=[0, 1, 2])
    enemy, targets = still.enemy.copy(), still.targets.copy()
    for _ in range(50):
        still.step(np.zeros(3, dtype=np.int64))
    np.testing.assert_array_equal(still.enemy, enemy)
    np.testing.assert_array_equal(still.targets, targets)
    wide, plain = VectorPuckWorld(1, track_radius=0.3), VectorPuckWorld(1)
    for env in (wide, plain):
        env.reset(seeds=[4])
        env.agent[0], env.targets[0, 0] = [0.5, 0.5], [0.5, 0.7]  # 0.2 away from T1
    assert wide.step(np.array([4]))[1][0] & 1 and not plain.step(np.array([4]))[1][0] & 1


def test_the_defaults_are_the_task_and_bad_values_fail_when_made() -> None:
    from cra_lang.envs.puckworld import ENEMY_SPEED, TRACK_RADIUS, Dynamics

    assert Dynamics() == Dynamics(ENEMY_SPEED, 1.0, TRACK_RADIUS)
    for kwargs, message in [({"enemy_speed": -0.1}, "enemy_speed must be a number in"),
                            ({"target_speed": "fast"}, "target_speed must be a number in"),
                            ({"track_radius": 0.0}, "track_radius must be a number in"),
                            ({"enemy_speed": True}, "enemy_speed must be a number in")]:
        with pytest.raises(ValueError, match=message):
            VectorPuckWorld(2, **kwargs)
        with pytest.raises(ValueError, match=message):
            gym.make("PuckWorld-v0", **kwargs)


def test_target_velocities_are_observed_when_asked() -> None:
    from cra_lang.envs.vector_box import ground_dim

    env = gym.make("PuckWorld-v0", target_velocity=True, target_speed=0.5)
    obs, _ = env.reset(seed=3)
    inner = env.unwrapped
    assert obs.shape == (18,) and env.observation_space.shape == (18,)
    np.testing.assert_array_equal(obs[12:], inner.target_vel.reshape(6).astype(np.float32))
    assert env.observation_space.contains(obs)
    np.testing.assert_allclose(env.observation_space.high[12:],
                               np.repeat([0.002, 0.003, 0.004], 2), rtol=1e-6)
    assert ground_dim("PuckWorld-v0", {"target_velocity": True}) == 18
    assert ground_dim("PuckWorld-v0", {}) == 12
    with pytest.raises(ValueError, match="target_velocity needs moving targets"):
        VectorPuckWorld(2, target_velocity=True, target_speed=0.0)
    with pytest.raises(ValueError, match="target_velocity must be true or false"):
        gym.make("PuckWorld-v0", target_velocity="yes")
