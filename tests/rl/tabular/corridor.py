"""A 1-D corridor: the smallest labelled env on which every tabular algorithm must *learn*.

Cells 0..4, start at 2; arriving at cell 0 labels `a`, arriving at cell 4 labels `g`.  The task
(SPEC) is "see a, then g": a random walk rarely does it within the horizon, a learnt policy does
in 6 steps.  Importing this module registers `Corridor-v0`, so subprocess workers can make it
as "tests.rl.tabular.corridor:Corridor-v0".
"""

from __future__ import annotations

from typing import Any, ClassVar

import gymnasium as gym
from gymnasium import spaces

from cra_lang.envs.base import LabelledEnv

SPEC = """\
machine a_then_g
horizon 30

propositions a, g exclusive
counters n

states u0, u1
start u0
accept done
reject fail

u0 -> u1   on a do n += 1
u0 -> fail on g
u0 -> u0   otherwise
u1 -> done on g and n != 0 reward 1
u1 -> u1   otherwise
"""

ENV_ID = "tests.rl.tabular.corridor:Corridor-v0"


class Corridor(LabelledEnv):
    propositions: ClassVar[tuple[str, ...]] = ("a", "g")
    exclusive: ClassVar[bool] = True

    def __init__(self, length: int = 5, max_steps: int = 30) -> None:
        self.length, self.max_steps = length, max_steps
        self.num_states = length
        self.observation_space = spaces.Discrete(length)
        self.action_space = spaces.Discrete(2)  # 0 left, 1 right
        self._pos, self._t = length // 2, 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._pos, self._t = self.length // 2, 0
        return self._pos, self._info(frozenset())

    def step(self, action: int):
        prev = self._pos
        self._pos = min(max(prev + (1 if action == 1 else -1), 0), self.length - 1)
        self._t += 1
        labels: frozenset[str] = frozenset()
        if self._pos != prev and self._pos == 0:
            labels = frozenset({"a"})
        elif self._pos != prev and self._pos == self.length - 1:
            labels = frozenset({"g"})
        return self._pos, 0.0, False, self._t >= self.max_steps, self._info(labels)


if "Corridor-v0" not in gym.registry:
    gym.register(id="Corridor-v0", entry_point=Corridor)
