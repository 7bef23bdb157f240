"""pycrm's LetterWorld example around the one machine port (cra_lang.bench.pycrm_anbcn).

pyrewardmachines 1.1.1 ships no environment, so its LetterWorld example is re-created from
TristanBester/pycrm: the ground env from `examples/letter/ground.py` (commit f0a9cf64), the
labelling function and cross product from `examples/introduction/core/{label,crossproduct}.py`
(commit f0ab92d0); rendering is dropped.  The machine is not the example's but the port of
specs/letterworld/anbcn.cra that the machine benchmark verifies (see pycrm_anbcn), so every
benchmark on LetterWorld compares against one pycrm machine and can check, before timing, that
both sides step alike.  Its `sample_counter_configurations()` is the example's, u in {0, 1} x
c in 0..5: 12 counterfactual experiences per step.

This module imports pycrm and gymnasium at its top; load it with
`cra_lang.bench.common.load_pycrm("cra_lang.bench.pycrm_letterworld")`.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from pycrm.crossproduct import CrossProduct
from pycrm.label import LabellingFunction

from cra_lang.bench.pycrm_anbcn import AnBCnCountingRewardMachine, Symbol

MAX_STEPS = 100


class PycrmLetterWorld(gym.Env):
    """pycrm examples/letter/ground.py: A turns into B with probability 0.1 per visit."""

    RIGHT, LEFT, UP, DOWN = 0, 1, 2, 3
    A_POSITION = np.array([1, 1])
    C_POSITION = np.array([1, 5])
    N_ROWS, N_COLS = 3, 7

    def __init__(self) -> None:
        self.action_space = gym.spaces.Discrete(4)
        self.observation_space = gym.spaces.Box(low=0, high=100, shape=(3,), dtype=np.int32)

    def reset(self, *, seed: int | None = None, options: dict | None = None
              ) -> tuple[np.ndarray, dict]:
        self.symbol_seen = False
        self.agent_position = np.array([1, 3])
        return self._get_obs(), {}

    def _get_obs(self) -> np.ndarray:
        symbol_seen = np.array([1]) if self.symbol_seen else np.array([0])
        return np.concatenate([symbol_seen, self.agent_position])

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict]:
        self._update_agent_position(action)
        if not self.symbol_seen and np.array_equal(self.agent_position, self.A_POSITION):
            self.symbol_seen = np.random.random() < 0.1
        return self._get_obs(), 0, False, False, {}

    def _update_agent_position(self, action: int) -> None:
        row, col = self.agent_position
        if action == self.RIGHT:
            n_row, n_col = row, col + 1 if col < self.N_COLS - 1 else col
        elif action == self.LEFT:
            n_row, n_col = row, col - 1 if col > 0 else col
        elif action == self.UP:
            n_col, n_row = col, row - 1 if row > 0 else row
        elif action == self.DOWN:
            n_col, n_row = col, row + 1 if row < self.N_ROWS - 1 else row
        else:
            raise ValueError(f"Invalid action {action}.")
        self.agent_position = (n_row, n_col)


class PycrmLetterLabels(LabellingFunction[np.ndarray, int]):
    """pycrm examples/introduction/core/label.py."""

    A_B_POSITION = np.array([1, 1])
    C_POSITION = np.array([1, 5])

    @LabellingFunction.event
    def test_symbol_a(self, obs: np.ndarray, action: int, next_obs: np.ndarray) -> Any:
        if next_obs[0] == 0 and np.array_equal(next_obs[1:], self.A_B_POSITION):
            return Symbol.A
        return None

    @LabellingFunction.event
    def test_symbol_b(self, obs: np.ndarray, action: int, next_obs: np.ndarray) -> Any:
        if next_obs[0] == 1 and np.array_equal(next_obs[1:], self.A_B_POSITION):
            return Symbol.B
        return None

    @LabellingFunction.event
    def test_symbol_c(self, obs: np.ndarray, action: int, next_obs: np.ndarray) -> Any:
        if next_obs[0] == 1 and np.array_equal(next_obs[1:], self.C_POSITION):
            return Symbol.C
        return None


class PycrmLetterCrossProduct(CrossProduct):
    """pycrm examples/introduction/core/crossproduct.py: observation (ground 3, u, c)."""

    def __init__(self, ground_env: gym.Env, crm: Any, lf: Any, max_steps: int) -> None:
        super().__init__(ground_env, crm, lf, max_steps)
        self.observation_space = gym.spaces.Box(low=0, high=100, shape=(5,), dtype=np.int32)
        self.action_space = self.ground_env.action_space

    def _get_obs(self, ground_obs: np.ndarray, u: int, c: tuple[int, ...]) -> np.ndarray:
        return np.array([ground_obs[0], ground_obs[1], ground_obs[2], u, c[0]])

    def to_ground_obs(self, obs: np.ndarray) -> np.ndarray:
        # the ground part is obs[:-2]; pycrm's default strips a one-hot state this obs lacks
        return obs[:-2]


def make_cross_product(crm: Any = None) -> PycrmLetterCrossProduct:
    """The example's cross product around the anbcn port (or `crm`), 100 steps an episode."""
    machine = AnBCnCountingRewardMachine() if crm is None else crm
    return PycrmLetterCrossProduct(PycrmLetterWorld(), machine, PycrmLetterLabels(),
                                   max_steps=MAX_STEPS)
