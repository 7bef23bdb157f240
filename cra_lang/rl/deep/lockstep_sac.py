"""K seeds of SAC, counterfactual SAC or CRM-SAC in lockstep, as SB3's SAC trains each.

With ``actor_rows=real`` the actor and entropy losses read only the sampled rows of the
configuration each step's agent was in (the critics still learn from all): the counterfactual
configurations' policies are then not pushed towards actions their critic has never seen
taken there (docs/deep.md, "c-SAC's actor on real rows").

The continuous-action twin of `lockstep_agent.DeepLockstep`, driven by the same
`lockstep.run`: K generic Box-action lanes (`vector_box.GenericBoxVectorEnv`), one batched
machine step for every seed's rows (`rows.BatchedRows`: "none", "configs" or "states", with no
|U| scaling and no β, as `continuous` builds SB3's), K replay buffers holding actions scaled to
[-1, 1] (`replay.StackedReplay`), and K actors and twin critics (`stacked_sac.StackedSAC`).

The schedule is SB3's `SAC.learn` with one env per seed: uniform random actions for the first
`learning_starts` steps, then the actor's stochastic actions; every `train_freq` env steps,
once more than `learning_starts` steps were taken, `gradient_steps` gradient steps, each with
a Polyak critic-target update.  Greedy evaluation is SB3's deterministic action tanh(mean).

Seed k's randomness comes from generators keyed by k (network init, random actions, action
noise, batch sampling, update noise), so its curve is the same alone or in any batch
(tests/rl/deep/test_lockstep_sac.py); it differs from the SB3 path's, whose streams are SB3's.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch

from cra_lang.machine.machine import Machine
from cra_lang.rl.deep.lockstep_agent import DeepLockstep, SeedStreams
from cra_lang.rl.deep.rows import BatchedRows
from cra_lang.rl.deep.stacked_sac import SACConfig, StackedSAC
from cra_lang.rl.presets import DeepHyper
from cra_lang.rl.registry import DeepAlgo

STREAM_KEYS = (11, 12, 13, 14)  # per seed: random actions, action noise, sampling, update noise


class SACStreams(SeedStreams):
    """Per-seed generators of everything random in a SAC run but the network init: SeedStreams'
    two (random actions in place of ε draws, and batch sampling) and two for Gaussian noise."""

    def __init__(self, seeds: Sequence[int], batch: int, action_dim: int):
        super().__init__(seeds, batch, keys=(STREAM_KEYS[0], STREAM_KEYS[2]))
        self.act, self.update = ([np.random.default_rng([int(s), key]) for s in seeds]
                                 for key in (STREAM_KEYS[1], STREAM_KEYS[3]))
        self.a_dim = action_dim

    def uniform_actions(self) -> np.ndarray:
        """(K, A) actions uniform in [-1, 1] (SB3's `action_space.sample()`, scaled)."""
        return np.stack([g.uniform(-1.0, 1.0, self.a_dim) for g in self.explore]).astype(
            np.float32)

    def action_noise(self) -> torch.Tensor:
        """(K, 1, A) standard normal draws for this step's exploration actions."""
        return torch.from_numpy(np.stack([g.standard_normal((1, self.a_dim), np.float32)
                                          for g in self.act]))

    def update_noise(self) -> tuple[torch.Tensor, torch.Tensor]:
        """(K, B, A) draws for the current and the next actions of one gradient step."""
        both = np.stack([g.standard_normal((2, self.batch, self.a_dim), np.float32)
                         for g in self.update])
        t = torch.from_numpy(both)
        return t[:, 0], t[:, 1]


class SACLockstep(DeepLockstep):
    """K seeds of one SAC-learner algorithm, their envs, buffers and networks."""

    def __init__(self, algo: DeepAlgo, machine: Machine, configs: Any, scale: float,
                 env_id: str, env_kwargs: dict[str, Any], hyper: DeepHyper,
                 seeds: Sequence[int], steps: int, device: torch.device):
        k = self._start(algo, machine, hyper, seeds, steps, env_id, env_kwargs, device)
        if not getattr(self.env, "continuous", False):
            raise ValueError(f"{algo.name} needs a continuous (Box) action space")
        g, a = self.env.obs_dim, self.env.action_dim
        self._buffers(BatchedRows(algo, machine, configs, self.env.propositions, hyper.gamma,
                                  hyper.omega, mark_real=hyper.actor_rows == "real"), k,
                      scale, action_dim=a)
        self.sac = StackedSAC(g + machine.num_states + self.counter_width, a,
                              hyper.net_arch, self.seeds,
                              SACConfig(hyper.gamma, hyper.learning_rate, hyper.tau), device)
        self.streams = SACStreams(self.seeds, self.plan.batch, a)
        self.a_low, self.a_high = self.env.action_low, self.env.action_high
        self._scaled = np.zeros((k, a), dtype=np.float32)

    def to_env(self, scaled: np.ndarray) -> np.ndarray:
        """Actions in [-1, 1] to the env's bounds (SB3's `unscale_action`)."""
        return self.a_low + 0.5 * (scaled + 1.0) * (self.a_high - self.a_low)

    def act(self, obs: np.ndarray, u: np.ndarray, c: np.ndarray, t: int) -> np.ndarray:
        """SB3's `_sample_action` per seed: uniform before learning_starts, then the actor's
        stochastic action; the buffer keeps the scaled action."""
        if t <= self.hyper.learning_starts:
            scaled = self.streams.uniform_actions()
        else:
            x = self.encode(obs[:, None], u[:, None], c[:, None, :])
            noise = self.streams.action_noise().to(self.device)
            scaled = self.sac.stochastic(x, noise)[:, 0].cpu().numpy()
        self._scaled = scaled
        return self.to_env(scaled)

    def store(self, obs: np.ndarray, actions: np.ndarray, nxt: np.ndarray, u: np.ndarray,
              c: np.ndarray, labels: np.ndarray, feats: dict[str, np.ndarray] | None,
              ground_term: np.ndarray) -> None:
        """The step's rows with the scaled actions `act` chose (see `DeepLockstep.store`)."""
        super().store(obs, self._scaled, nxt, u, c, labels, feats, ground_term)

    def greedy_actions(self, x: torch.Tensor) -> np.ndarray:
        """Deterministic actions (K·E, A) in the env's bounds: tanh(mean), unscaled."""
        return self.to_env(self.sac.deterministic(x).reshape(-1, self.sac.a_dim).cpu().numpy())

    def train(self) -> None:
        """`gradient_steps` SAC gradient steps for every seed on its own batches and noise."""
        size = self.replay.size()
        real = self.hyper.actor_rows == "real"
        for _ in range(self.plan.gradient_steps):
            batch = self.replay.sample(self.streams.indices(size), with_real=real)
            n_pi, n_next = (n.to(self.device) for n in self.streams.update_noise())
            self.sac.update(*batch[:5], n_pi, n_next, batch[5] if real else None)
            self.updates += 1

    def after_step(self, t: int) -> None:
        """SB3's train-frequency check after env step t (targets move inside `update`)."""
        h = self.hyper
        if t % h.train_freq == 0 and t > h.learning_starts and self.replay.size() > 0:
            self.train()


__all__ = ["SACLockstep", "SACStreams"]
