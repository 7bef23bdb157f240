"""K SAC agents in one set of tensors: SB3's SAC update for many seeds at once.

Each seed's actor (ReLU MLP to the mean and log-std of a tanh-squashed Gaussian, SB3's
`Actor` with its two heads as one output layer) and twin critics (SB3's `ContinuousCritic`:
two ReLU MLPs on [obs, action]) live in rows of flat parameter tensors, laid out as
`stacked.Layout` lays out a Q-network: a forward pass is one `torch.baddbmm` per layer over
every seed (and both critics), `StackedQ.forward`'s.  Unlike `stacked.StackedQ` the backward
is autograd's: SAC's losses (entropy coefficient, soft Bellman, reparameterised actor loss) are
three graphs per step, and a hand-written backward for them was not attempted (the profile in
docs/benchmarks.md, "Counterfactual SAC on HalfCheetah", has autograd's share).

`StackedSAC.update` is one gradient step of SB3's `SAC.train` (automatic entropy coefficient,
target entropy −|A|, one critic target updated by Polyak averaging every step), in SB3's
order: entropy coefficient, critics, actor, target.  The Gaussian noise is an argument, so a
test can give SB3 and this the same draws.  Every loss is a sum over seeds of that seed's
mean over its batch, and Adam is elementwise, so seeds never mix: seed k's parameters are the
same alone or in a batch (tests/rl/deep/test_stacked_sac.py).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import torch

from cra_lang.rl.deep.stacked import Layout, StackedQ, init_params

Tensor = torch.Tensor

LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0  # SB3's sac.policies bounds on the actor's log-std
TANH_EPS = 1e-6  # SB3's TanhBijector epsilon in the squashed log-probability
ACTOR_STREAM, CRITIC_STREAMS = 3, (4, 5)  # init_params streams (0 is StackedQ's, 1 options')
_LOG_SQRT_2PI = math.log(math.sqrt(2 * math.pi))


@dataclass(frozen=True)
class SACConfig:
    """SB3 SAC's update settings (its defaults where the presets do not say)."""

    gamma: float = 0.99
    learning_rate: float = 3e-4
    tau: float = 0.005
    init_log_alpha: float = 0.0  # SB3's ent_coef="auto": log(1.0)
    adam_eps: float = 1e-8  # torch.optim.Adam's default, which SB3 uses


def mlp(layout: Layout, flat: Tensor, x: Tensor) -> Tensor:
    """A ReLU MLP per row of `flat` (R, P) on x (R, B, in) -> (R, B, out)."""
    return StackedQ.forward(layout.views(flat), x)


class StackedSAC:
    """Actors, twin critics, critic targets and entropy coefficients of K seeds."""

    def __init__(self, obs_dim: int, action_dim: int, hidden: Sequence[int], seeds: list[int],
                 cfg: SACConfig, device: torch.device | str = "cpu",
                 actor: Tensor | None = None, critic: Tensor | None = None):
        self.cfg, self.a_dim, k = cfg, int(action_dim), len(seeds)
        self.actor_layout = Layout((obs_dim, *hidden, 2 * self.a_dim))
        self.critic_layout = Layout((obs_dim + self.a_dim, *hidden, 1))
        if actor is None:
            actor = init_params(self.actor_layout, seeds, stream=ACTOR_STREAM)
        if critic is None:  # rows (seed 0 critic 0, seed 0 critic 1, seed 1 critic 0, ...)
            pair = [init_params(self.critic_layout, seeds, stream=s) for s in CRITIC_STREAMS]
            critic = torch.stack(pair, dim=1).reshape(2 * k, -1)
        self.actor = actor.to(device).clone().contiguous().requires_grad_(True)
        self.critic = critic.to(device).clone().contiguous().requires_grad_(True)
        self.critic_target = self.critic.detach().clone()
        self.log_alpha = torch.full((k,), cfg.init_log_alpha, device=device,
                                    requires_grad=True)
        self.target_entropy = -float(self.a_dim)
        lr, eps = cfg.learning_rate, cfg.adam_eps
        self.opt_actor = torch.optim.Adam([self.actor], lr=lr, eps=eps)
        self.opt_critic = torch.optim.Adam([self.critic], lr=lr, eps=eps)
        self.opt_alpha = torch.optim.Adam([self.log_alpha], lr=lr, eps=eps)
        self.updates = 0

    @property
    def k(self) -> int:
        return int(self.log_alpha.shape[0])

    # -- the policy ---------------------------------------------------------------------------
    def _gaussian(self, actor: Tensor, obs: Tensor) -> tuple[Tensor, Tensor]:
        """Mean and clamped log-std (K, B, A) of the pre-tanh Gaussian."""
        out = mlp(self.actor_layout, actor, obs)
        mean, log_std = out[..., :self.a_dim], out[..., self.a_dim:]
        return mean, torch.clamp(log_std, LOG_STD_MIN, LOG_STD_MAX)

    def sample(self, obs: Tensor, noise: Tensor, actor: Tensor | None = None
               ) -> tuple[Tensor, Tensor]:
        """Squashed actions (K, B, A) and their log-probabilities (K, B) for noise ~ N(0, 1).

        As SB3's `SquashedDiagGaussianDistribution`: Normal(mean, std).log_prob of the
        pre-tanh sample, summed over dimensions, minus Σ log(1 − tanh² + 1e-6).
        """
        mean, log_std = self._gaussian(self.actor if actor is None else actor, obs)
        std = log_std.exp()
        g = mean + std * noise
        a = torch.tanh(g)
        var = std ** 2
        logp = (-((g - mean) ** 2) / (2 * var) - std.log() - _LOG_SQRT_2PI).sum(-1)
        return a, logp - torch.log(1 - a ** 2 + TANH_EPS).sum(-1)

    @torch.no_grad()
    def deterministic(self, obs: Tensor) -> Tensor:
        """The greedy actions tanh(mean) (K, B, A): SB3's `predict(deterministic=True)`."""
        return torch.tanh(self._gaussian(self.actor, obs)[0])

    @torch.no_grad()
    def stochastic(self, obs: Tensor, noise: Tensor) -> Tensor:
        """Exploration actions (K, B, A) for the given noise."""
        return self.sample(obs, noise)[0]

    def q(self, critic: Tensor, obs: Tensor, actions: Tensor) -> Tensor:
        """Both critics' values (K, 2, B) of (obs, actions) (K, B, ·)."""
        k, b = obs.shape[0], obs.shape[1]
        x = torch.cat([obs, actions], dim=-1)
        x = x[:, None].expand(k, 2, b, x.shape[-1]).reshape(2 * k, b, x.shape[-1])
        return mlp(self.critic_layout, critic, x).view(k, 2, b)

    # -- one gradient step --------------------------------------------------------------------
    def update(self, obs: Tensor, actions: Tensor, reward: Tensor, nxt: Tensor, done: Tensor,
               noise_pi: Tensor, noise_next: Tensor, actor_rows: Tensor | None = None) -> None:
        """SB3 `SAC.train`'s gradient step for every seed: obs (K, B, D), actions (K, B, A),
        reward / done (K, B), and the N(0, 1) noise of the current and next actions.

        `actor_rows` (K, B) of 0/1 restricts the entropy-coefficient and actor losses to the
        marked rows (their mean; a seed with none marked gets a zero loss); None is SB3's
        mean over the whole batch.  The critics always learn from every row."""
        cfg = self.cfg
        a_pi, logp = self.sample(obs, noise_pi)
        alpha = self.log_alpha.detach().exp()[:, None]
        alpha_loss = -(self.log_alpha[:, None] * (logp + self.target_entropy).detach())
        self._step(self.opt_alpha, _batch_mean(alpha_loss, actor_rows).sum())
        with torch.no_grad():
            a_next, logp_next = self.sample(nxt, noise_next)
            q_next = self.q(self.critic_target, nxt, a_next).min(dim=1).values
            target = reward + (1 - done) * cfg.gamma * (q_next - alpha * logp_next)
        q = self.q(self.critic, obs, actions)
        critic_loss = 0.5 * ((q - target[:, None]) ** 2).mean(2).sum(1)
        self._step(self.opt_critic, critic_loss.sum())
        q_pi = self.q(self.critic, obs, a_pi).min(dim=1).values
        self._step(self.opt_actor, _batch_mean(alpha * logp - q_pi, actor_rows).sum())
        with torch.no_grad():
            self.critic_target.mul_(1 - cfg.tau).add_(self.critic, alpha=cfg.tau)
        self.updates += 1

    @staticmethod
    def _step(opt: torch.optim.Optimizer, loss: Tensor) -> None:
        opt.zero_grad()
        loss.backward()
        opt.step()


def _batch_mean(x: Tensor, rows: Tensor | None) -> Tensor:
    """Per-seed mean of x (K, B) over the batch -> (K,): every row, or the marked ones."""
    if rows is None:
        return x.mean(1)
    return (x * rows).sum(1) / rows.sum(1).clamp(min=1.0)


__all__ = ["LOG_STD_MAX", "LOG_STD_MIN", "SACConfig", "StackedSAC", "mlp"]
