"""Extended PuckWorld: dynamics, proposition radii, features and a scripted tracker."""

from __future__ import annotations

import numpy as np
import pytest

from cra_lang.envs.base import DOWN, LEFT, RIGHT, UP
from cra_lang.envs.puckworld import (
    ENEMY_RADIUS,
    ENEMY_SPEED,
    ENEMY_START_DIST,
    MAX_SPEED,
    NOOP,
    TARGET_SPEEDS,
    TRACK_RADIUS,
    PuckWorld,
)

FAR_TARGETS = [[0.9, 0.9], [0.9, 0.1], [0.1, 0.9]]


def placed(agent, enemy=(0.05, 0.05), targets=None, seed: int = 0) -> PuckWorld:
    env = PuckWorld()
    env.reset(seed=seed)
    env.set_state(agent=agent, agent_vel=(0.0, 0.0), enemy=enemy,
                  targets=FAR_TARGETS if targets is None else targets)
    env.target_vel[:] = 0.0  # keep the geometry of the test exact
    return env


def test_reset_starts_clear_of_every_radius() -> None:
    env = PuckWorld()
    for seed in range(50):
        obs, _ = env.reset(seed=seed)
        assert env.current_labels() == frozenset()
        assert np.linalg.norm(env.agent - env.enemy) >= ENEMY_START_DIST
        assert np.all(obs[2:4] == 0.0)


@pytest.mark.parametrize("i", [0, 1, 2])
def test_target_label_fires_near_target(i: int) -> None:
    targets = [list(t) for t in FAR_TARGETS]
    targets[i] = [0.5, 0.5 + 0.8 * TRACK_RADIUS]
    env = placed((0.5, 0.5), targets=targets)
    assert env.step(NOOP)[4]["labels"] == {f"T{i + 1}"}


def test_target_label_respects_the_radius() -> None:
    env = placed((0.5, 0.5), targets=[[0.5, 0.5 + 1.2 * TRACK_RADIUS], *FAR_TARGETS[1:]])
    assert env.step(NOOP)[4]["labels"] == frozenset()


def test_enemy_label_and_labels_are_not_exclusive() -> None:
    env = placed((0.5, 0.5), enemy=(0.5 + 0.9 * ENEMY_RADIUS, 0.5),
                 targets=[[0.5, 0.52], [0.48, 0.5], FAR_TARGETS[2]])
    assert env.step(NOOP)[4]["labels"] == {"T1", "T2", "E"}
    assert not PuckWorld.exclusive


def test_enemy_chases_the_agent() -> None:
    env = placed((0.5, 0.5), enemy=(0.9, 0.5))
    before = np.linalg.norm(env.agent - env.enemy)
    env.step(NOOP)
    assert np.linalg.norm(env.agent - env.enemy) == pytest.approx(before - ENEMY_SPEED)


def test_targets_move_at_their_own_speeds() -> None:
    env = PuckWorld()
    env.reset(seed=4)
    env.set_state(targets=[[0.5, 0.5]] * 3)
    before = env.targets.copy()
    env.step(NOOP)
    assert np.linalg.norm(env.targets - before, axis=1) == pytest.approx(TARGET_SPEEDS)


def test_actions_accelerate_in_their_direction() -> None:
    for action, direction in ((UP, (0, 1)), (RIGHT, (1, 0)), (DOWN, (0, -1)), (LEFT, (-1, 0))):
        env = placed((0.5, 0.5))
        env.step(action)
        assert np.sign(env.agent_vel).tolist() == list(direction)
    env = placed((0.5, 0.5))
    env.step(NOOP)
    assert env.agent.tolist() == [0.5, 0.5]


def test_bodies_stay_in_the_arena_and_speed_is_bounded() -> None:
    env = PuckWorld()
    env.reset(seed=1)
    env.action_space.seed(1)
    for t in range(1000):
        obs, _, _, truncated, info = env.step(RIGHT if t % 200 < 150 else UP)
        assert env.observation_space.contains(obs)
        assert np.all(np.abs(env.agent_vel) <= MAX_SPEED)
        feats = info["features"]
        assert np.allclose(obs[0:2], feats["agent"]) and np.allclose(obs[4:6], feats["enemy"])
        for i in range(3):
            assert np.allclose(obs[6 + 2 * i: 8 + 2 * i], feats[f"t{i + 1}"])
    assert truncated


def _chase(env: PuckWorld, i: int) -> int:
    """Bang-bang tracker: accelerate along the axis of the largest predicted error."""
    goal = env.targets[i] + 3.0 * env.target_vel[i]
    err = goal - (env.agent + 5.0 * env.agent_vel)
    axis = int(np.argmax(np.abs(err)))
    if abs(err[axis]) < 0.01:
        return NOOP
    if axis == 0:
        return RIGHT if err[0] > 0 else LEFT
    return UP if err[1] > 0 else DOWN


def _tracks_in_order(seed: int, n: int = 10) -> bool:
    """True when the tracker sees T1 n times, then T2 n times, then T3 n times, without E and
    without touching a target that is not due yet."""
    env = PuckWorld()
    env.reset(seed=seed)
    phase, left = 0, n
    for _ in range(1000):
        labels = env.step(_chase(env, phase))[4]["labels"]
        if "E" in labels or labels & {f"T{j + 1}" for j in range(phase + 1, 3)}:
            return False
        if f"T{phase + 1}" in labels:
            left -= 1
            if left == 0:
                phase, left = phase + 1, n
                if phase == 3:
                    return True
    return False


def test_a_scripted_tracker_can_track_the_targets_in_order() -> None:
    assert sum(_tracks_in_order(seed) for seed in range(20)) >= 5


def test_relative_frame_observations_lie_in_its_space() -> None:
    env = PuckWorld(observation="relative")
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(1)
    for _ in range(300):
        assert env.observation_space.contains(obs)
        np.testing.assert_allclose(obs[4:6], env.enemy - env.agent, atol=1e-6)
        np.testing.assert_allclose(obs[6:].reshape(3, 2), env.targets - env.agent, atol=1e-6)
        obs, *_ = env.step(int(rng.integers(0, 5)))


@pytest.mark.parametrize("kwargs", [{"observation": "ego"}, {"max_steps": "abc"},
                                    {"max_steps": -1}])
def test_bad_arguments_fail_when_the_env_is_made(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        PuckWorld(**kwargs)
