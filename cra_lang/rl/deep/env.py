"""The product envs a deep run needs: built, scaled, decoded and vectorised.

Every deep builder makes the same three kinds of `CRAEnv` over the same configuration set and
counter scale: one that generates counterfactual experience, the training envs (vectorised
without SB3's per-step deepcopy) and one for greedy evaluation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from cra_lang.machine.counterfactual import ConfigurationSet, configuration_set
from cra_lang.machine.machine import Machine
from cra_lang.rl.deep.normalize import scaled_ground
from cra_lang.rl.encoding import CounterCode, counter_code
from cra_lang.rl.product import CRAEnv


def counter_scale(configs: ConfigurationSet) -> float:
    """Divide counters by their largest reachable magnitude so the network sees [-1, 1]."""
    c = np.abs(configs.counters)
    return float(max(1, c.max())) if c.size else 1.0


def make_product(env_id: str, machine: Machine, seed: int | None = None,
                 env_kwargs: dict[str, Any] | None = None, scale: float | None = None,
                 obs_normalize: str = "off", counter_encoding: str = "scaled") -> CRAEnv:
    """A product env of the registered ground env `env_id`, seeded when `seed` is given.

    `obs_normalize` scales the ground observation before the product encoding
    (`normalize.scaled_ground`; "off": the ground env as it is); `counter_encoding` chooses
    the counters' columns (`cra_lang.rl.encoding`; "scaled": counters / `scale`).
    """
    import cra_lang.envs  # noqa: F401 - registers the environments

    ground = scaled_ground(gym.make(env_id, **(env_kwargs or {})), obs_normalize)
    env = CRAEnv(ground, machine, configurations=configuration_set(machine, "reachable-or-seen"),
                 counter_scale=scale, counter_code=counter_code(machine, counter_encoding))
    if seed is not None:
        env.reset(seed=seed)
        env.action_space.seed(seed)
    return env


@dataclass(frozen=True)
class Products:
    """How one run makes its product envs: same ground env, machine, counter scale,
    ground-observation scaling (`DeepHyper.obs_normalize`) and counter columns
    (`DeepHyper.counter_encoding`)."""

    env_id: str
    machine: Machine
    env_kwargs: dict[str, Any] | None
    scale: float
    obs_normalize: str = "off"
    counter_encoding: str = "scaled"

    @classmethod
    def of(cls, env_id: str, machine: Machine, env_kwargs: dict[str, Any] | None = None,
           obs_normalize: str = "off", counter_encoding: str = "scaled") -> Products:
        """The scale comes from the configuration set of a probe env (Appendix C)."""
        probe = make_product(env_id, machine, env_kwargs=env_kwargs,
                             obs_normalize=obs_normalize)
        return cls(env_id, machine, env_kwargs, counter_scale(probe.configs), obs_normalize,
                   counter_encoding)

    def make(self, seed: int | None = None) -> CRAEnv:
        return make_product(self.env_id, self.machine, seed, self.env_kwargs, self.scale,
                            self.obs_normalize, self.counter_encoding)


@dataclass(frozen=True)
class Decoder:
    """Machine configurations back from product observations (Appendix C layout, batched)."""

    n_states: int
    n_counters: int
    scale: float
    code: CounterCode | None = None  # one-hot / thermometer counter columns

    @classmethod
    def of(cls, env: CRAEnv) -> Decoder:
        return cls(env.machine.num_states, env.machine.num_counters, env.counter_scale or 1.0,
                   env.counter_code)

    @property
    def counter_width(self) -> int:
        """Columns the counters take at the end of an observation."""
        return self.n_counters if self.code is None else self.code.width

    def counters(self, columns: np.ndarray) -> np.ndarray:
        """Counter values (N, k) of their columns (N, width)."""
        if self.code is not None:
            return self.code.decode(columns)
        return np.rint(columns.astype(np.float64) * self.scale).astype(np.int64)

    def __call__(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        obs = np.asarray(obs).reshape(-1, np.asarray(obs).shape[-1])
        u = self.n_states
        end = obs.shape[1] - self.counter_width
        states = np.argmax(obs[:, end - u:end], axis=1)
        return states, self.counters(obs[:, end:])


def vec_env(factories: list[Callable[[], gym.Env]]):
    """SB3's DummyVecEnv without the per-step deepcopy of every info dict.

    The product env returns a fresh info dict each step (labels, features, configuration), so
    the defensive deepcopy SB3 makes is pure cost: a third of the non-learning time of a CDQN
    step on PuckWorld (scripts/bench_cdqn.py --profile).  `step_wait` overrides the public
    VecEnv method with DummyVecEnv's own steps, through its public buffers and helpers.
    """
    from copy import deepcopy

    from stable_baselines3.common.vec_env import DummyVecEnv
    from stable_baselines3.common.vec_env.util import dict_to_obs

    class SharedInfoVecEnv(DummyVecEnv):
        def step_wait(self):
            for i in range(self.num_envs):
                obs, self.buf_rews[i], term, trunc, self.buf_infos[i] = self.envs[i].step(
                    self.actions[i])
                self.buf_dones[i] = term or trunc
                self.buf_infos[i]["TimeLimit.truncated"] = trunc and not term
                if self.buf_dones[i]:
                    self.buf_infos[i]["terminal_observation"] = obs
                    obs, self.reset_infos[i] = self.envs[i].reset()
                for key in self.keys:
                    self.buf_obs[key][i] = obs if key is None else obs[key]
            return (dict_to_obs(self.observation_space, deepcopy(self.buf_obs)),
                    np.copy(self.buf_rews), np.copy(self.buf_dones), list(self.buf_infos))

    return SharedInfoVecEnv(factories)


__all__ = ["Decoder", "Products", "configuration_set", "counter_scale", "make_product",
           "vec_env"]
