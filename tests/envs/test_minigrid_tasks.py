"""The MiniGrid counting task (cra_lang/envs/minigrid_tasks.py, specs/minigrid/door_cycles.cra):
the environment's events, both observations, the spec on scripted episodes, and `cra train` on a
tiny budget.  Needs the minigrid extra (CI installs `.[all,test]`, which includes it)."""

from __future__ import annotations

import json
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("minigrid", reason="needs the minigrid extra: pip install 'cra-lang[minigrid]'")

import cra_lang
from cra_lang.cli.main import main
from cra_lang.envs import LabelledGym
from cra_lang.envs import minigrid_tasks as mt
from cra_lang.rl.product import CRAEnv

SPEC = Path(__file__).resolve().parents[2] / "specs" / "minigrid" / "door_cycles.cra"
LEFT, RIGHT, FORWARD, TOGGLE = range(4)
WALK_TO_GOAL = [FORWARD, FORWARD, RIGHT, FORWARD, LEFT, FORWARD]
"""From the door's west side, the door open: through it and onto the goal (5, 3)."""


def cycles(n: int) -> list[int]:
    """Step to the door, open and close it `n` times, open it once more."""
    return [FORWARD] + [TOGGLE, TOGGLE] * n + [TOGGLE]


def product(**kwargs) -> CRAEnv:
    ground = LabelledGym("DoorCycles-Symbolic-v0", "cra_lang.envs.minigrid_tasks:labels",
                         propositions=mt.propositions(), exclusive=True, env_kwargs=kwargs)
    return CRAEnv(ground, cra_lang.load_machine(SPEC))


def play(env: CRAEnv, n: int, actions: list[int]) -> tuple[float, bool, list[frozenset]]:
    env.reset(seed=0, options={"n": n})
    total, labels = 0.0, []
    for a in actions:
        _, r, terminated, truncated, info = env.step(a)
        total += r
        labels.append(info["labels"])
        if terminated or truncated:
            return total, terminated, labels
    return total, False, labels


@pytest.mark.parametrize("n", [1, 2, 3])
def test_exactly_n_cycles_then_the_goal_pays_one(n: int) -> None:
    total, terminated, labels = play(product(), n, cycles(n) + WALK_TO_GOAL)
    assert (total, terminated) == (1.0, True)
    assert labels[0] == {f"n{n}"}  # the instruction, alone, on the first step
    assert sum("closed" in s for s in labels) == n
    assert labels[-1] == {"goal"}


@pytest.mark.parametrize("n, done", [(2, 1), (2, 3), (1, 0)])
def test_a_wrong_count_reaches_the_goal_unpaid(n: int, done: int) -> None:
    total, terminated, labels = play(product(), n, cycles(done) + WALK_TO_GOAL)
    assert total == 0.0 and terminated
    if done < n:
        assert labels[-1] == {"goal"}  # the goal with cycles left over is the `fail` state


def test_n_is_drawn_per_episode_and_shown() -> None:
    env = gym.make("DoorCycles-Symbolic-v0")
    seen = set()
    for seed in range(40):
        obs, info = env.reset(seed=seed)
        x, y, direction, door_open, n = _decode(env, obs)
        assert (x, y, direction, door_open) == (*mt.START, mt.START_DIR, False)
        assert n == info["n"] and str(n) in env.unwrapped.mission
        seen.add(n)
    assert seen == {1, 2, 3}


def _decode(env: gym.Env, obs: int) -> tuple[int, int, int, bool, int]:
    wrapper = env
    while not isinstance(wrapper, mt.SymbolicDoorCycles):
        wrapper = wrapper.env
    return wrapper.decode(obs)


def test_symbolic_encoding_round_trips_and_fills_the_space() -> None:
    wrapper = mt.make_symbolic()
    codes = {wrapper.encode(x, y, d, o, n) for x in range(1, 6) for y in range(1, 4)
             for d in range(4) for o in (False, True) for n in (1, 2, 3)}
    assert codes == set(range(wrapper.num_states))
    for code in (0, 17, wrapper.num_states - 1):
        assert wrapper.encode(*wrapper.decode(code)) == code


@pytest.mark.parametrize("env_id", ["DoorCycles-Symbolic-v0", "DoorCycles-Flat-v0"])
def test_random_episodes_stay_in_their_spaces(env_id: str) -> None:
    env = gym.make(env_id, max_steps=30)
    obs, _ = env.reset(seed=1)
    env.action_space.seed(1)
    for _ in range(100):
        assert env.observation_space.contains(obs)
        obs, _, terminated, truncated, info = env.step(env.action_space.sample())
        assert not (info["door_opened"] and info["door_closed"])
        if terminated or truncated:
            obs, _ = env.reset()


def test_flat_observation_shows_n_and_the_door() -> None:
    env = mt.make_flat()
    obs, _ = env.reset(seed=0, options={"n": 2})
    assert obs[-3:].tolist() == [0.0, 1.0, 0.0]
    obs2, *_ = env.step(FORWARD)
    obs3, *_ = env.step(TOGGLE)  # the door ahead opens: the view changes
    assert not np.array_equal(obs2, obs3)


def _train(out: Path, env: str, algos: str, steps: int, seeds: int, preset: str) -> dict:
    """`cra train` on the DoorCycles spec with the shipped labelling function; its summary."""
    assert main(["train", str(SPEC), "--env", env, "--labels",
                 "cra_lang.envs.minigrid_tasks:labels", "--algo", algos, "--steps", str(steps),
                 "--seeds", str(seeds), "--eval-every", "300", "--eval-episodes", "1", "--preset",
                 preset, "--quiet", "--workers", "1", "--out", str(out)]) == 0
    return json.loads((out / "summary.json").read_text())


def test_cra_train_tabular_on_a_tiny_budget(tmp_path: Path) -> None:
    summary = _train(tmp_path / "o", "DoorCycles-Symbolic-v0", "ql,cql,crm", 600, 2,
                     "reward-machines")
    assert {a: summary[a]["runs"] for a in ("ql", "cql", "crm")} == {"ql": 2, "cql": 2, "crm": 2}


@pytest.mark.slow
def test_cra_train_deep_on_the_flat_observation(tmp_path: Path) -> None:
    pytest.importorskip("stable_baselines3", reason="needs the deep extra")
    summary = _train(tmp_path / "o", "DoorCycles-Flat-v0", "dqn,cdqn", 300, 1, "smoke")
    assert {a: summary[a]["runs"] for a in ("dqn", "cdqn")} == {"dqn": 1, "cdqn": 1}
