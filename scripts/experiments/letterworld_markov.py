"""LetterWorld with a Markov observation: (cell, has A been replaced by B) instead of (cell, letter
of the agent's own cell).  A diagnostic environment for docs/results.md, not a library env.

Why: in `LetterWorld-v0` the label of stepping into the A/B cell from a neighbour is A or B
depending on hidden state (how many A's were seen against the episode's N), so the labelling
function is not a function of (s, a, s') as the thesis's labelled MDP assumes.  Counterfactual
experience then carries transitions that are impossible in the configuration it is credited to
(a B entry credited to <u0, 0>), which hurts HCRA (r-) and RS-CRA (the trap potential).  With
this observation the label is determined by (s, a, s') and those transitions go to states the
configuration never meets.

Use (scripts/experiments/letterworld.sh markov does this):
    PYTHONPATH=scripts/experiments cra train ... --env letterworld_markov:LetterWorldMarkov-v0
"""

from __future__ import annotations

import gymnasium as gym
from gymnasium import spaces

from cra_lang.envs.letterworld import LETTER_A, LetterWorld


class LetterWorldMarkov(LetterWorld):
    """`LetterWorld` whose observation is cell * 2 + (A already replaced)."""

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.num_states = self.width * self.height * 2
        self.observation_space = spaces.Discrete(self.num_states)

    def _obs(self) -> int:
        x, y = self.position
        replaced = self.letter_at(self.a_cell) != LETTER_A
        return (y * self.width + x) * 2 + int(replaced)


if "LetterWorldMarkov-v0" not in gym.registry:
    gym.register(id="LetterWorldMarkov-v0", entry_point=LetterWorldMarkov)
