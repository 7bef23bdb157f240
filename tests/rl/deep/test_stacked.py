"""The stacked update is SB3's DQN update: same weights + same batches -> same parameters.

One seed of `StackedQ` starts from the weights of an SB3 DQN built by the SB3 path
(`build_dqn`, CDQN on PuckWorld: |U|-scaled batch, β gradient steps per training call); both are
fed the same 100 batches (SB3's `train` through its replay buffer's `sample`), target updates
at the same points, and the parameters must agree to 1e-5.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
import torch
from stable_baselines3.common.buffers import ReplayBufferSamples
from stable_baselines3.common.logger import configure
from stable_baselines3.common.utils import polyak_update

from cra_lang import load_machine
from cra_lang.rl.deep.dqn import build_dqn
from cra_lang.rl.deep.stacked import Layout, StackedQ, UpdateConfig, init_params
from cra_lang.rl.presets import deep_hyper
from cra_lang.rl.registry import deep_variant

SPEC = "specs/puckworld/t1t2t3_sparse.cra"


def flat(net: torch.nn.Module) -> torch.Tensor:
    """An SB3 Q-network's parameters in StackedQ's row layout (weights transposed)."""
    layers = [m for m in net.modules() if isinstance(m, torch.nn.Linear)]
    return torch.cat([torch.cat([m.weight.detach().T.reshape(-1), m.bias.detach()])
                      for m in layers])[None]


def sb3_cdqn(lr: float, tau: float):
    preset = deep_hyper("a3-sparse", learning_rate=lr, tau=tau, learning_starts=0)
    model, _ = build_dqn(deep_variant("cdqn"), load_machine(SPEC), "PuckWorld-v0", preset, 3,
                         1000)
    model.set_logger(configure(None, []))
    return model, preset


def batches(n: int, size: int, dim: int, actions: int, seed: int) -> list[ReplayBufferSamples]:
    """Random batches whose rewards are large enough that gradient clipping engages."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        def obs():
            return torch.tensor(rng.uniform(0, 1, (size, dim)), dtype=torch.float32)
        out.append(ReplayBufferSamples(
            obs(), torch.tensor(rng.integers(0, actions, (size, 1))), obs(),
            torch.tensor((rng.random((size, 1)) < 0.1), dtype=torch.float32),
            torch.tensor(rng.normal(0, 30, (size, 1)), dtype=torch.float32)))
    return out


@pytest.mark.parametrize("tau", [1.0, 0.5])
def test_hundred_updates_agree_with_sb3(tau: float) -> None:
    torch.set_num_threads(1)
    model, preset = sb3_cdqn(lr=1e-3, tau=tau)
    model.max_grad_norm = 0.05  # SB3 reads it in train(); low, so that clipping engages
    dim, n_act = model.observation_space.shape[0], int(model.action_space.n)
    sizes = (dim, *preset.net_arch, n_act)
    ours = StackedQ(Layout(sizes), flat(model.q_net),
                    UpdateConfig(model.gamma, 1e-3, model.max_grad_norm, tau=tau))
    data = batches(100, model.batch_size, dim, n_act, seed=1)
    feed = iter(data)
    model.replay_buffer.sample = lambda batch_size, env=None: next(feed)
    assert model.gradient_steps == preset.beta  # β gradient steps per training call
    clipped = 0
    for call in range(100 // model.gradient_steps):
        model.train(gradient_steps=model.gradient_steps, batch_size=model.batch_size)
        for b in data[call * model.gradient_steps:(call + 1) * model.gradient_steps]:
            ours.update(b.observations[None], b.actions[None, :, 0], b.rewards[None, :, 0],
                        b.next_observations[None], b.dones[None, :, 0])
            clipped += int(ours.last_grad_norm[0] > model.max_grad_norm)
        if call % 3 == 2:  # a target update (SB3's _on_step calls exactly this)
            polyak_update(model.q_net.parameters(), model.q_net_target.parameters(), tau)
            ours.sync_target()
    assert clipped > 0, "the batches never exercised gradient clipping"
    assert torch.allclose(flat(model.q_net), ours.params, atol=1e-5, rtol=0)
    assert torch.allclose(flat(model.q_net_target), ours.target, atol=1e-5, rtol=0)
    assert not torch.allclose(flat(model.q_net), ours.target)  # the target lags: not trivial


def test_forward_equals_sb3_q_net() -> None:
    model, preset = sb3_cdqn(lr=1e-4, tau=1.0)
    dim = model.observation_space.shape[0]
    sizes = (dim, *preset.net_arch, int(model.action_space.n))
    ours = StackedQ(Layout(sizes), flat(model.q_net), UpdateConfig())
    x = torch.rand(64, dim)
    with torch.no_grad():
        want = model.q_net(x)
    assert torch.allclose(ours.q_values(x[None])[0], want, atol=1e-6)
    assert torch.equal(ours.greedy(x[None])[0], want.argmax(dim=1))


def test_init_is_per_seed_and_like_nn_linear() -> None:
    layout = Layout((20, 64, 64, 5))
    both, alone = init_params(layout, [4, 9]), init_params(layout, [9])
    assert torch.equal(both[1], alone[0]) and not torch.equal(both[0], both[1])
    (w0, w1), _ = layout.slices()[0]
    bound = 1 / np.sqrt(20)
    assert float(both[:, w0:w1].abs().max()) <= bound
    assert float(both[:, w0:w1].std()) == pytest.approx(bound / np.sqrt(3), rel=0.1)


def test_double_q_target_values_the_online_argmax_with_the_target_network() -> None:
    layout = Layout((6, 16, 4))
    q = StackedQ(layout, init_params(layout, [0, 1]), UpdateConfig(gamma=0.9, double_q=True))
    q.params.add_(0.3 * torch.randn_like(q.params))  # online and target networks now differ
    nxt, reward, done = torch.rand(2, 32, 6), torch.rand(2, 32), torch.zeros(2, 32)
    done[:, :4] = 1.0
    online, target = q.forward(q.w, nxt), q.forward(q.w_target, nxt)
    pick = target.gather(2, online.argmax(dim=2, keepdim=True)).squeeze(2)
    want = reward + (1.0 - done) * 0.9 * pick
    assert torch.equal(q.td_target(reward, nxt, done), want)
    plain = StackedQ(layout, q.params.clone(), UpdateConfig(gamma=0.9))
    plain.target.copy_(q.target)
    assert torch.equal(plain.td_target(reward, nxt, done),
                       reward + (1.0 - done) * 0.9 * target.amax(dim=2))
    assert not torch.equal(pick, target.amax(dim=2))  # the two targets really differ here
