"""A trivial counting task for deep-algorithm tests: press A exactly three times, then B.

The ground observation is constant, so only the counter in the product observation tells the
agent how many A's it has pressed: the task needs the machine's memory.
"""

from __future__ import annotations

from typing import ClassVar

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from cra_lang.envs.base import LabelledEnv

SPEC = """
machine press3
horizon 8
propositions A, B exclusive
counters n = 3
states u0
start u0
accept done
reject fail
u0 -> u0   on A and n != 0 do n -= 1
u0 -> done on B and n == 0 reward 1
u0 -> fail on (B and n != 0) or (A and n == 0)
u0 -> u0   on not (A or B)
"""


class Press(LabelledEnv):
    """Action 0 reports A, action 1 reports B; truncated after `max_steps` steps."""

    propositions: ClassVar[tuple[str, ...]] = ("A", "B")
    exclusive: ClassVar[bool] = True

    def __init__(self, max_steps: int = 8):
        self.max_steps = max_steps
        self.observation_space = spaces.Box(0.0, 1.0, shape=(1,), dtype=np.float32)
        self.action_space = spaces.Discrete(2)
        self._t = 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._t = 0
        return np.zeros(1, dtype=np.float32), self._info(frozenset())

    def step(self, action):
        self._t += 1
        label = frozenset({"A" if int(action) == 0 else "B"})
        return (np.zeros(1, dtype=np.float32), 0.0, False, self._t >= self.max_steps,
                self._info(label))


ENV_ID = "PressToy-v0"
if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="tests.rl.deep.toy:Press")


class PressContinuous(Press):
    """Continuous actions in [-1, 1]: a > 0 reports A, otherwise B (for SAC/TD3)."""

    def __init__(self, max_steps: int = 8):
        super().__init__(max_steps)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(1,), dtype=np.float32)

    def step(self, action):
        return super().step(0 if float(np.asarray(action).reshape(-1)[0]) > 0 else 1)


CONTINUOUS_ENV_ID = "PressToyContinuous-v0"
if CONTINUOUS_ENV_ID not in gym.registry:
    gym.register(id=CONTINUOUS_ENV_ID, entry_point="tests.rl.deep.toy:PressContinuous")
