"""LetterWorld: A is observed N times, then B, then C any number of times (on arrival)."""

from __future__ import annotations

import numpy as np
import pytest

from cra_lang.envs.base import DOWN, LEFT, RIGHT, UP
from cra_lang.envs.letterworld import LETTER_A, LETTER_B, LETTER_C, NONE, LetterWorld

Cell = tuple[int, int]


def path(src: Cell, dst: Cell) -> list[int]:
    """Shortest action sequence on an open grid (no walls in LetterWorld)."""
    dx, dy = dst[0] - src[0], dst[1] - src[1]
    return [RIGHT if dx > 0 else LEFT] * abs(dx) + [UP if dy > 0 else DOWN] * abs(dy)


def run(env: LetterWorld, actions: list[int]) -> list[frozenset[str]]:
    return [env.step(a)[4]["labels"] for a in actions]


def bounce(env: LetterWorld, cell: Cell, times: int) -> list[int]:
    """Actions that enter ``cell`` ``times`` times (step out below and back in)."""
    acts = path(env.position, cell) + [DOWN, UP] * (times - 1)
    return acts


@pytest.mark.parametrize("n", [1, 2, 3])
def test_scripted_policy_observes_an_b_cn(n: int) -> None:
    env = LetterWorld()
    env.reset(seed=0, options={"n": n})
    labels = run(env, bounce(env, env.a_cell, n))
    labels += run(env, [DOWN, UP])  # A has turned into B: one more visit observes B
    labels += run(env, path(env.position, env.c_cell) + [DOWN, UP] * (n - 1))
    seen = [next(iter(s)) for s in labels if s]
    assert seen == ["A"] * n + ["B"] + ["C"] * n


def test_observation_encodes_position_and_letter() -> None:
    env = LetterWorld()
    obs, _ = env.reset(seed=0, options={"n": 1})
    assert env.decode(obs) == (3, 1, NONE)
    for a in path((3, 1), (1, 1))[:-1]:
        obs = env.step(a)[0]
    assert env.decode(obs) == (2, 1, NONE)
    obs, _, _, _, info = env.step(LEFT)
    # The single A is observed, and the cell already shows the B that replaced it.
    assert info["labels"] == {"A"} and env.decode(obs) == (1, 1, LETTER_B)
    obs = env.step(DOWN)[0]
    obs, _, _, _, info = env.step(UP)
    assert info["labels"] == {"B"} and env.decode(obs) == (1, 1, LETTER_B)
    for x in range(env.width):
        for y in range(env.height):
            for letter in (NONE, LETTER_A, LETTER_B, LETTER_C):
                assert env.decode(env.encode(x, y, letter)) == (x, y, letter)
                assert 0 <= env.encode(x, y, letter) < env.num_states


def test_labels_hold_on_arrival_only() -> None:
    """A move off the grid leaves the agent in place and observes nothing."""
    env = LetterWorld(a_cell=(0, 1), start=(2, 1))
    env.reset(seed=0, options={"n": 3})
    assert run(env, [LEFT, LEFT]) == [frozenset(), {"A"}]
    assert run(env, [LEFT, LEFT]) == [frozenset(), frozenset()]
    assert run(env, [RIGHT, LEFT]) == [frozenset(), {"A"}]


def test_c_is_observed_any_number_of_times() -> None:
    env = LetterWorld()
    env.reset(seed=0, options={"n": 1})
    labels = run(env, path((3, 1), (5, 1)) + [DOWN, UP] * 20)
    assert sum(1 for s in labels if s == {"C"}) == 21


def test_separate_b_cell_appears_only_after_n_as() -> None:
    env = LetterWorld(b_cell=(1, 2))
    env.reset(seed=0, options={"n": 2})
    assert env.letter_at((1, 2)) == NONE and env.letter_at((1, 1)) == LETTER_A
    run(env, bounce(env, env.a_cell, 2))
    assert env.letter_at((1, 1)) == NONE and env.letter_at((1, 2)) == LETTER_B
    assert run(env, [UP]) == [{"B"}]


def test_n_is_uniform_over_1_to_3_by_default() -> None:
    env = LetterWorld()
    counts = np.bincount([env.reset(seed=s)[1]["n"] for s in range(300)], minlength=4)
    assert counts[0] == 0 and all(counts[1:] > 60)


def test_n_distribution_is_configurable() -> None:
    env = LetterWorld(n_min=4, n_max=5)
    assert {env.reset(seed=s)[1]["n"] for s in range(40)} == {4, 5}
    geo = LetterWorld(n_sampler=lambda rng: int(rng.geometric(0.5)))
    ns = [geo.reset(seed=s)[1]["n"] for s in range(200)]
    assert min(ns) >= 1 and max(ns) > 3


def test_bad_layouts_are_rejected() -> None:
    with pytest.raises(ValueError):
        LetterWorld(a_cell=(9, 9))
    with pytest.raises(ValueError):
        LetterWorld(c_cell=(1, 1))
    with pytest.raises(ValueError):
        LetterWorld(n_min=0)
