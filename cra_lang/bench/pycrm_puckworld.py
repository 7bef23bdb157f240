"""pycrm's PuckWorld example (TristanBester/pycrm examples/discrete/core), re-created for 1.1.1.

The wheel does not ship it.  Ground dynamics, labelling thresholds, transition expressions and
reward functions are copied from examples/discrete/core/{ground.py, label.py, machine.py,
crossproduct.py}; changed: the debug `print` in reset dropped, observations float32 instead of
the example's int32 (which would truncate positions in SB3's buffers), the CRM ported to the
1.1.1 `pycrm` import path, and `sample_counter_configurations` widened from [(0, 0, 0)] to 11
configurations so both sides of the CDQN benchmark generate the same number of counterfactuals
(3 states x 11 = 33).  This is a different task from specs/puckworld/t1t2t3_sparse.cra (its
rewards are dense); cra_lang.bench.cdqn compares the work each library does around SB3, and
checks that work is equal before timing.

This module imports pycrm and gymnasium at its top; load it with
`cra_lang.bench.common.load_pycrm("cra_lang.bench.pycrm_puckworld")`.
"""

from __future__ import annotations

from collections.abc import Callable
from enum import Enum, auto
from typing import Any

import gymnasium as gym
import numpy as np
from pycrm.automaton import CountingRewardMachine
from pycrm.crossproduct import CrossProduct
from pycrm.label import LabellingFunction


class PycrmPuckWorld(gym.Env):
    """examples/discrete/core/ground.py of TristanBester/pycrm (rendering and print removed)."""

    RIGHT, LEFT, UP, DOWN = 0, 1, 2, 3

    def __init__(self) -> None:
        super().__init__()
        self.observation_space = gym.spaces.Box(low=-np.inf, high=np.inf, shape=(12,))
        self.action_space = gym.spaces.Discrete(4)
        self.target_one_pos = np.array([0.0, 0.0])
        self.target_two_pos = np.array([0.0, 0.0])
        self.target_three_pos = np.array([0.0, 0.0])

    def reset(self, *, seed: int | None = None, options: dict | None = None
              ) -> tuple[np.ndarray, dict]:
        super().reset(seed=seed)
        self.agent_pos = np.array([0.0, 0.0])
        self.agent_vel = np.array([0.0, 0.0])
        self.adversary_pos = np.array([0.8, 0.8])
        self._set_target_one_pos()
        self._set_target_two_pos()
        self._set_target_three_pos()
        return self._get_obs(), {}

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict]:
        self._update_agent_position_velocity(action)
        self._update_adversary_position()
        if np.linalg.norm(self.agent_pos - self.target_one_pos) < 0.15:
            self._set_target_one_pos()
        if np.linalg.norm(self.agent_pos - self.target_two_pos) < 0.15:
            self._set_target_two_pos()
        if np.linalg.norm(self.agent_pos - self.target_three_pos) < 0.15:
            self._set_target_three_pos()
        return self._get_obs(), 0.0, False, False, {}

    def _update_agent_position_velocity(self, action: int) -> None:
        if action == self.RIGHT:
            self.agent_vel[0] += 0.05
        elif action == self.LEFT:
            self.agent_vel[0] -= 0.05
        elif action == self.UP:
            self.agent_vel[1] += 0.05
        elif action == self.DOWN:
            self.agent_vel[1] -= 0.05
        self.agent_vel += np.random.normal(0, 0.01, size=2)
        self.agent_vel = np.clip(self.agent_vel, -0.15, 0.15)
        self.agent_pos += self.agent_vel
        for k in range(2):
            if self.agent_pos[k] < -1.0:
                self.agent_pos[k] = 1.0
            elif self.agent_pos[k] > 1.0:
                self.agent_pos[k] = -1.0

    def _update_adversary_position(self) -> None:
        d = self.agent_pos - self.adversary_pos
        self.adversary_pos += np.sign(d) * 0.005

    def _get_obs(self) -> np.ndarray:
        return np.concatenate((self.agent_pos, self.agent_vel, self.target_one_pos,
                               self.target_two_pos, self.target_three_pos,
                               self.adversary_pos), dtype=np.float32)

    def _resample(self, others: list[np.ndarray]) -> np.ndarray:
        while True:
            p = np.random.uniform(-1.0, 1.0, size=2)
            if all(np.linalg.norm(p - o) > 0.45 for o in others):
                return p

    def _set_target_one_pos(self) -> None:
        self.target_one_pos = self._resample([self.target_two_pos, self.target_three_pos])

    def _set_target_two_pos(self) -> None:
        self.target_two_pos = self._resample([self.target_one_pos, self.target_three_pos])

    def _set_target_three_pos(self) -> None:
        self.target_three_pos = self._resample([self.target_one_pos, self.target_two_pos])


class Symbol(Enum):
    T_1 = auto()
    T_2 = auto()
    T_3 = auto()
    A = auto()


class PuckWorldLabellingFunction(LabellingFunction[np.ndarray, np.ndarray]):
    """examples/discrete/core/label.py: near a target (0.125) or the adversary (0.1)."""

    TARGET_THRESHOLD = 0.125
    ADVERSARY_THRESHOLD = 0.1

    def _near(self, next_obs: np.ndarray, lo: int, thr: float) -> bool:
        return np.linalg.norm(next_obs[:2] - next_obs[lo:lo + 2]) < thr

    @LabellingFunction.event
    def test_target_one(self, obs: np.ndarray, action: int, next_obs: np.ndarray) -> Any:
        return Symbol.T_1 if self._near(next_obs, 4, self.TARGET_THRESHOLD) else None

    @LabellingFunction.event
    def test_target_two(self, obs: np.ndarray, action: int, next_obs: np.ndarray) -> Any:
        return Symbol.T_2 if self._near(next_obs, 6, self.TARGET_THRESHOLD) else None

    @LabellingFunction.event
    def test_target_three(self, obs: np.ndarray, action: int, next_obs: np.ndarray) -> Any:
        return Symbol.T_3 if self._near(next_obs, 8, self.TARGET_THRESHOLD) else None

    @LabellingFunction.event
    def test_adversary(self, obs: np.ndarray, action: int, next_obs: np.ndarray) -> Any:
        return Symbol.A if self._near(next_obs, 10, self.ADVERSARY_THRESHOLD) else None


Reward = Callable[[np.ndarray, int, np.ndarray], float]


def nav(lo: int, offset: float) -> Reward:
    """The example's navigation reward: minus the distance to the target at obs[lo:lo+2]."""

    def reward(obs: np.ndarray, action: int, next_obs: np.ndarray) -> float:
        return -float(np.linalg.norm(next_obs[:2] - next_obs[lo:lo + 2])) - offset
    return reward


ORDER = {  # each state's edges, in pycrm's first-match order
    0: ("T_1 / (Z,-,-)", "T_1 / (NZ,-,-)", "T_2 / (-,-,-)", "T_3 / (-,-,-)", "A / (-,-,-)",
        "/ (-,-,-)"),
    1: ("T_1 / (-,-,-)", "T_2 / (-,Z,-)", "T_2 / (-,NZ,-)", "T_3 / (-,-,-)", "A / (-,-,-)",
        "/ (-,-,-)"),
    2: ("T_1 / (-,-,-)", "T_2 / (-,-,-)", "T_3 / (-,-,Z)", "T_3 / (-,-,NZ)", "A / (-,-,-)",
        "/ (-,-,-)"),
}


class PuckWorldCountingRewardMachine(CountingRewardMachine):
    """examples/discrete/core/machine.py on the 1.1.1 import path; 33 counterfactuals."""

    def __init__(self) -> None:
        super().__init__(env_prop_enum=Symbol)

    @property
    def u_0(self) -> int:
        return 0

    @property
    def c_0(self) -> tuple[int, ...]:
        return (0, 0, 0)

    def sample_counter_configurations(self) -> list[tuple[int, ...]]:
        # widened from [(0, 0, 0)]: 3 states x 11 = 33 counterfactuals, as on our side
        return [(k, k, k) for k in range(11)]

    def _get_state_transition_function(self) -> dict:
        nxt = {0: {"T_1 / (Z,-,-)": 1}, 1: {"T_2 / (-,Z,-)": 2}, 2: {"T_3 / (-,-,Z)": -1}}
        return {u: {e: nxt[u].get(e, u) for e in ORDER[u]} for u in ORDER}

    def _get_counter_transition_function(self) -> dict:
        dec = {0: {"T_1 / (NZ,-,-)": (-1, 0, 0)}, 1: {"T_2 / (-,NZ,-)": (0, -1, 0)},
               2: {"T_3 / (-,-,NZ)": (0, 0, -1)}}
        return {u: {e: dec[u].get(e, (0, 0, 0)) for e in ORDER[u]} for u in ORDER}

    def _get_reward_transition_function(self) -> dict:
        hit = {0: ("T_1 / (Z,-,-)", "T_1 / (NZ,-,-)"), 1: ("T_2 / (-,Z,-)", "T_2 / (-,NZ,-)"),
               2: ("T_3 / (-,-,Z)", "T_3 / (-,-,NZ)")}
        navs = {0: nav(4, 10), 1: nav(6, 5), 2: nav(8, 0)}
        return {u: {e: (100 if e in hit[u] else navs[u]) for e in ORDER[u]} for u in ORDER}


class PuckWorldCrossProduct(CrossProduct):
    """examples/discrete/core/crossproduct.py with float32 observations (ground 12, u, c)."""

    def __init__(self, ground_env: gym.Env, crm: Any, lf: Any, max_steps: int) -> None:
        super().__init__(ground_env, crm, lf, max_steps)
        # the example declares int32, which would truncate positions in SB3's buffers
        self.observation_space = gym.spaces.Box(low=-np.inf, high=np.inf, shape=(16,),
                                                dtype=np.float32)
        self.action_space = self.ground_env.action_space

    def _get_obs(self, ground_obs: np.ndarray, u: int, c: tuple[int, ...]) -> np.ndarray:
        return np.concatenate((ground_obs, np.array([u, *c]))).astype(np.float32)

    def to_ground_obs(self, obs: np.ndarray) -> np.ndarray:
        return obs[:12]


def make_pycrm_env(max_steps: int = 1000) -> PuckWorldCrossProduct:
    """The example's labelling function, CRM and cross product on pycrm 1.1.1."""
    return PuckWorldCrossProduct(PycrmPuckWorld(), PuckWorldCountingRewardMachine(),
                                 PuckWorldLabellingFunction(), max_steps)
