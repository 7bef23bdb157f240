"""The stacked SAC update is SB3's SAC update: same weights, batches and noise -> same parameters.

One seed of `StackedSAC` starts from the weights of an SB3 SAC built by the SB3 path
(`build_continuous`, c-SAC on the continuous counting toy); both are fed the same 100 batches
(SB3's `train` through its replay buffer's `sample`) and the same Gaussian draws (SB3's through
`Normal.rsample`), and actor, critics, critic target and entropy coefficient must agree to 1e-5.
Seeds do not mix: seed k of a batch of three equals seed k alone.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
import torch
from stable_baselines3.common.buffers import ReplayBufferSamples
from stable_baselines3.common.logger import configure

from cra_lang import load_machine
from cra_lang.rl.deep.continuous import build_continuous
from cra_lang.rl.deep.stacked_sac import SACConfig, StackedSAC
from cra_lang.rl.presets import SB3_CONTINUOUS
from cra_lang.rl.registry import deep_variant
from tests.rl.deep import toy

PRESET = replace(SB3_CONTINUOUS, learning_starts=0, batch_size=32, net_arch=(16, 16),
                 learning_rate=1e-3)


def rows(linears: list[torch.nn.Linear]) -> torch.Tensor:
    """Linear layers in `Layout`'s row order (weights transposed to (in, out), then bias)."""
    return torch.cat([torch.cat([m.weight.detach().T.reshape(-1), m.bias.detach()])
                      for m in linears])


def actor_row(actor) -> torch.Tensor:
    """SB3's actor (latent MLP, mu and log_std heads) with the two heads as one layer."""
    hidden = [m for m in actor.latent_pi if isinstance(m, torch.nn.Linear)]
    head = torch.nn.Linear(actor.mu.in_features, 2 * actor.mu.out_features)
    with torch.no_grad():
        head.weight.copy_(torch.cat([actor.mu.weight, actor.log_std.weight]))
        head.bias.copy_(torch.cat([actor.mu.bias, actor.log_std.bias]))
    return rows([*hidden, head])[None]


def critic_rows(critic) -> torch.Tensor:
    """SB3's twin critics as rows (critic 0, critic 1) of one seed."""
    return torch.stack([rows([m for m in q if isinstance(m, torch.nn.Linear)])
                        for q in critic.q_networks])


def sb3_csac():
    model, _ = build_continuous(deep_variant("c-sac"), load_machine(toy.SPEC),
                                toy.CONTINUOUS_ENV_ID, PRESET, 3, 1000)
    model.set_logger(configure(None, []))
    return model


def batches(n: int, size: int, dim: int, a_dim: int, seed: int) -> list[ReplayBufferSamples]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        def t(x):
            return torch.tensor(x, dtype=torch.float32)
        out.append(ReplayBufferSamples(
            t(rng.uniform(0, 1, (size, dim))), t(rng.uniform(-1, 1, (size, a_dim))),
            t(rng.uniform(0, 1, (size, dim))), t(rng.random((size, 1)) < 0.2),
            t(rng.normal(0, 3, (size, 1))), None))
    return out


@pytest.mark.slow
def test_hundred_updates_agree_with_sb3(monkeypatch) -> None:
    torch.set_num_threads(1)
    model = sb3_csac()
    assert model.target_update_interval == 1 and model.ent_coef == "auto"
    dim, a_dim = model.observation_space.shape[0], model.action_space.shape[0]
    ours = StackedSAC(dim, a_dim, PRESET.net_arch, [0],
                      SACConfig(model.gamma, PRESET.learning_rate, model.tau),
                      actor=actor_row(model.actor), critic=critic_rows(model.critic))
    assert model.target_entropy == ours.target_entropy
    data = batches(100, model.batch_size, dim, a_dim, seed=1)
    rng = np.random.default_rng(2)
    noise = [torch.tensor(rng.standard_normal((2, model.batch_size, a_dim)),
                          dtype=torch.float32) for _ in data]
    feed, draws = iter(data), iter(d for pair in noise for d in pair)
    model.replay_buffer.sample = lambda batch_size, env=None: next(feed)
    monkeypatch.setattr(torch.distributions.Normal, "rsample",
                        lambda self, sample_shape=(): self.loc + self.scale * next(draws))
    model.train(gradient_steps=100, batch_size=model.batch_size)
    for b, (n_pi, n_next) in zip(data, noise, strict=True):
        ours.update(b.observations[None], b.actions[None], b.rewards[None, :, 0],
                    b.next_observations[None], b.dones[None, :, 0], n_pi[None], n_next[None])
    assert torch.allclose(actor_row(model.actor), ours.actor.detach(), atol=1e-5, rtol=0)
    assert torch.allclose(critic_rows(model.critic), ours.critic.detach(), atol=1e-5, rtol=0)
    assert torch.allclose(critic_rows(model.critic_target), ours.critic_target, atol=1e-5,
                          rtol=0)
    assert torch.allclose(model.log_ent_coef.detach(), ours.log_alpha.detach(), atol=1e-5)
    assert next(draws, None) is None  # SB3 drew exactly the noise it was given
    assert abs(float(ours.log_alpha.detach())) > 1e-3  # the entropy coefficient moved: not trivial
    assert not torch.allclose(ours.critic.detach(), ours.critic_target)  # the target lags


def test_a_seed_is_the_same_alone_or_in_a_batch() -> None:
    torch.set_num_threads(1)
    dim, a_dim, b = 6, 2, 16
    rng = np.random.default_rng(0)
    seeds = [4, 7, 9]
    steps = [[torch.tensor(rng.standard_normal(s), dtype=torch.float32)
              for s in ((3, b, dim), (3, b, a_dim), (3, b), (3, b, dim), (3, b),
                        (3, b, a_dim), (3, b, a_dim))] for _ in range(20)]
    batch = StackedSAC(dim, a_dim, (8, 8), seeds, SACConfig())
    alone = StackedSAC(dim, a_dim, (8, 8), [seeds[1]], SACConfig())
    assert torch.equal(batch.actor.detach()[1], alone.actor.detach()[0])
    for obs, act, rew, nxt, done, n1, n2 in steps:
        done = (done > 0).float()
        batch.update(obs, act.tanh(), rew, nxt, done, n1, n2)
        alone.update(obs[1:2], act[1:2].tanh(), rew[1:2], nxt[1:2], done[1:2], n1[1:2],
                     n2[1:2])
    assert torch.equal(batch.actor.detach()[1], alone.actor.detach()[0])
    assert torch.equal(batch.critic.detach()[2:4], alone.critic.detach())
    assert torch.equal(batch.log_alpha.detach()[1:2], alone.log_alpha.detach())
    assert not torch.equal(batch.actor.detach()[0], batch.actor.detach()[1])


def test_actor_rows_leave_unmarked_rows_out_of_the_policy_losses() -> None:
    """With `actor_rows`, the actor and entropy losses read only the marked rows: the policy
    noise of unmarked rows changes nothing; without it, the same change moves the actor.  The
    critics learn from every row either way (their step does not read the policy noise)."""
    torch.set_num_threads(1)
    dim, a_dim, b = 6, 2, 16
    rng = np.random.default_rng(1)
    obs, nxt = (torch.tensor(rng.standard_normal((2, b, dim)), dtype=torch.float32)
                for _ in range(2))
    act = torch.tensor(rng.uniform(-1, 1, (2, b, a_dim)), dtype=torch.float32)
    rew = torch.tensor(rng.standard_normal((2, b)), dtype=torch.float32)
    done = torch.zeros(2, b)
    n_pi, n_next = (torch.tensor(rng.standard_normal((2, b, a_dim)), dtype=torch.float32)
                    for _ in range(2))
    marked = torch.zeros(2, b)
    marked[:, ::4] = 1.0
    other = n_pi.clone()
    other[marked == 0] += 3.0  # a different policy draw on every unmarked row

    def one_update(noise: torch.Tensor, rows: torch.Tensor | None) -> StackedSAC:
        sac = StackedSAC(dim, a_dim, (8, 8), [3, 5], SACConfig())
        for _ in range(3):
            sac.update(obs, act, rew, nxt, done, noise, n_next, rows)
        return sac

    a, b_ = one_update(n_pi, marked), one_update(other, marked)
    for name in ("actor", "critic", "log_alpha"):
        assert torch.equal(getattr(a, name).detach(), getattr(b_, name).detach()), name
    assert not torch.equal(one_update(n_pi, None).actor.detach(),
                           one_update(other, None).actor.detach())
    every = one_update(n_pi, torch.ones(2, b))  # all rows marked = SB3's mean (to rounding)
    assert torch.allclose(every.actor.detach(), one_update(n_pi, None).actor.detach(),
                          atol=1e-6)
