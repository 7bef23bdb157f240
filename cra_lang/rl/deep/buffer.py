"""One counterfactual replay buffer for every Stable-Baselines3 off-policy agent.

Section 4.6.3: "we are only required to alter the manner in which transitions are inserted into
the buffer".  So this is SB3's `ReplayBuffer` with a different `add`: per env step it asks a
generator (`CRAEnv.counterfactual_experience`, one batched machine step) for the whole
counterfactual set of every env of a vectorised env and writes all rows at once.  Sampling,
timeouts and the learners (DQN, SAC, TD3) are SB3's own, untouched.

Rows are stored flat: the number of counterfactuals per env step varies (growing configuration
sets, terminal configurations skipped), so the SB3 ``(buffer_size, n_envs)`` layout is replaced
by ``(buffer_size, 1)`` and ``n_envs`` only says how many transitions `add` receives.

With action repeat or n-step returns the generator is a `segments.SpanGenerator`: `add` gets
one decision, the rows it returns are those of decision d − n + 1 (none before the n-th), each
with its own bootstrap discount γ^m, which `discounts=True` stores and `sample` hands to SB3's
DQN as `ReplayBufferSamples.discounts` (its TD target reads them in place of γ).  Their
`done` is the row's terminal flag (never a timeout: a span cut by a time limit bootstraps).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer

Experience = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]
"""(obs[N, D], action[N, ...], reward[N], next_obs[N, D], terminal[N]) of one env step."""

Generator = Callable[[np.ndarray, np.ndarray, np.ndarray, dict[str, Any]], Experience]
"""`CRAEnv.counterfactual_experience`-shaped: (obs, action, next_obs, info) -> Experience."""


class CounterfactualReplayBuffer(ReplayBuffer):
    """SB3 replay buffer that stores the counterfactual set of each env step (Algorithms 3, 4).

    `generator` None stores just the real transition (plain DQN), so every deep algorithm
    shares this class and differs only in parameters.  Truncation follows SB3's
    ``handle_timeout_termination``: a row is ``done`` when its machine configuration is
    terminal or the episode was cut, and ``timeout`` when only the time limit cut it, so SB3
    still bootstraps through time limits.  A real episode that ends because the *real* machine
    accepted or rejected does not end the counterfactual rows whose configuration goes on.
    """

    def __init__(
        self,
        buffer_size: int,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        device: th.device | str = "auto",
        n_envs: int = 1,
        optimize_memory_usage: bool = False,
        handle_timeout_termination: bool = True,
        generator: Generator | None = None,
        discounts: bool = False,
    ) -> None:
        if optimize_memory_usage:
            raise ValueError("the counterfactual buffer stores next_obs per row; "
                             "optimize_memory_usage is not supported")
        super().__init__(buffer_size, observation_space, action_space, device, n_envs=1,
                         optimize_memory_usage=False,
                         handle_timeout_termination=handle_timeout_termination)
        self.source_envs = n_envs
        self.generator = generator
        self.rows_added = 0  # total rows ever written (the reward-flux denominator of Fig 4.10)
        self.reward_added = 0.0  # total reward ever written (Section 4.6.2, "reward flux")
        # per-row bootstrap discounts (rows spanning several env steps), else SB3's γ
        self.discounts = np.zeros((self.buffer_size, 1), np.float32) if discounts else None

    # ------------------------------------------------------------------ insertion
    def experience(self, obs: np.ndarray, next_obs: np.ndarray, action: np.ndarray,
                   reward: np.ndarray, done: np.ndarray, infos: list[dict[str, Any]]
                   ) -> tuple[np.ndarray, ...]:
        """The rows one `add` call writes: (obs, next_obs, action, reward, done, timeout).

        Separate from `add` so tests can compare it with the generator row for row.
        """
        n = len(infos)
        obs = np.asarray(obs).reshape(n, *self.obs_shape)
        next_obs = np.asarray(next_obs).reshape(n, *self.obs_shape)
        action = np.asarray(action).reshape(n, self.action_dim)
        truncated = np.array([bool(i.get("TimeLimit.truncated", False)) for i in infos])
        if getattr(self.generator, "spans", False):
            return self._span_rows(obs, next_obs, action, done, infos)
        if self.generator is None:
            done_b = np.asarray(done, dtype=bool).reshape(n)
            parts = [(obs, next_obs, action, np.asarray(reward, dtype=np.float32).reshape(n),
                      done_b, truncated & done_b)]
        else:
            parts = []
            for i in range(n):
                c_obs, c_act, c_rew, c_next, c_term = self.generator(
                    obs[i], action[i], next_obs[i], infos[i])
                m = c_obs.shape[0]
                term = np.asarray(c_term, dtype=bool).reshape(m)
                cut = term | truncated[i]
                parts.append((c_obs.reshape(m, *self.obs_shape),
                              c_next.reshape(m, *self.obs_shape),
                              np.asarray(c_act).reshape(m, self.action_dim),
                              np.asarray(c_rew, dtype=np.float32).reshape(m),
                              cut, cut & ~term))
        if len(parts) == 1:
            return parts[0]
        return tuple(np.concatenate(col) for col in zip(*parts, strict=True))

    def _span_rows(self, obs: np.ndarray, next_obs: np.ndarray, action: np.ndarray,
                   done: np.ndarray, infos: list[dict[str, Any]]) -> tuple[np.ndarray, ...]:
        """Every env's rows of decision d − n + 1 (`segments.SpanGenerator`), with discounts."""
        done = np.asarray(done, dtype=bool).reshape(len(infos))
        parts = []
        for i, info in enumerate(infos):
            out = self.generator.decision(obs[i], action[i], next_obs[i], bool(done[i]), info)
            if out is None:
                continue
            x, a, r, x_next, term, disc = out
            m = x.shape[0]
            term = np.asarray(term, dtype=bool).reshape(m)
            parts.append((x.reshape(m, *self.obs_shape), x_next.reshape(m, *self.obs_shape),
                          np.asarray(a).reshape(m, self.action_dim),
                          np.asarray(r, dtype=np.float32).reshape(m), term,
                          np.zeros(m, dtype=bool), np.asarray(disc, np.float32).reshape(m)))
        if not parts:
            empty = np.zeros((0, *self.obs_shape), np.float32)
            return (empty, empty, np.zeros((0, self.action_dim)), np.zeros(0, np.float32),
                    np.zeros(0, bool), np.zeros(0, bool), np.zeros(0, np.float32))
        return tuple(np.concatenate(col) for col in zip(*parts, strict=True))

    def add(self, obs: np.ndarray, next_obs: np.ndarray, action: np.ndarray,
            reward: np.ndarray, done: np.ndarray, infos: list[dict[str, Any]]) -> None:
        """Write every env's counterfactual rows in one slice assignment (ring wrap-around)."""
        self.extend_rows(*self.experience(obs, next_obs, action, reward, done, infos))

    def extend_rows(self, obs: np.ndarray, next_obs: np.ndarray, action: np.ndarray,
                    reward: np.ndarray, done: np.ndarray, timeout: np.ndarray,
                    discount: np.ndarray | None = None) -> None:
        """Append rows; when more rows arrive than fit, the newest `buffer_size` are kept."""
        m = obs.shape[0]
        if m == 0:
            return
        action = np.asarray(action).reshape(m, self.action_dim)
        self.rows_added += m
        self.reward_added += float(np.sum(reward))
        if m > self.buffer_size:
            obs, next_obs, action, reward, done, timeout = (
                a[-self.buffer_size:] for a in (obs, next_obs, action, reward, done, timeout))
            discount = None if discount is None else discount[-self.buffer_size:]
            m = self.buffer_size
        start, end = self.pos, self.pos + m
        first = min(end, self.buffer_size) - start  # rows before the ring wraps
        cols = [(self.observations, obs), (self.next_observations, next_obs),
                (self.actions, action), (self.rewards, reward), (self.dones, done)]
        if self.handle_timeout_termination:
            cols.append((self.timeouts, timeout))
        if self.discounts is not None:
            if discount is None:
                raise ValueError("this buffer stores per-row discounts; the rows have none")
            cols.append((self.discounts, discount))
        for dst, src in cols:  # at most two contiguous slice writes per column
            dst[start:start + first, 0] = src[:first]
            if first < m:
                dst[:m - first, 0] = src[first:]
        if end >= self.buffer_size:
            self.full = True
        self.pos = end % self.buffer_size

    def _get_samples(self, batch_inds: np.ndarray, env: Any = None) -> Any:
        """SB3's samples, with the rows' own discounts when they span several env steps."""
        data = super()._get_samples(batch_inds, env)
        if self.discounts is None:
            return data
        return data._replace(discounts=self.to_torch(self.discounts[batch_inds, 0][:, None]))

    def stored_discounts(self) -> np.ndarray:
        """The stored rows' discounts, oldest first (as `stored`)."""
        n = self.size()
        order = (np.arange(n) + (self.pos if self.full else 0)) % self.buffer_size
        return self.discounts[order, 0]

    def stored(self) -> tuple[np.ndarray, ...]:
        """Everything held, oldest first: (obs, next_obs, action, reward, done, timeout)."""
        n = self.size()
        order = (np.arange(n) + (self.pos if self.full else 0)) % self.buffer_size
        return (self.observations[order, 0], self.next_observations[order, 0],
                self.actions[order, 0], self.rewards[order, 0], self.dones[order, 0],
                self.timeouts[order, 0])


__all__ = ["CounterfactualReplayBuffer", "Experience", "Generator"]
