"""K Q-networks in one set of tensors: SB3's DQN update for many seeds at once.

Each seed's MLP (ReLU hidden layers, SB3's `QNetwork` layout) lives in one row of a flat
parameter tensor (K, P); every layer's weight and bias is a view into that row, so a forward
pass is one `torch.baddbmm` per layer over all seeds, and Adam, gradient clipping and target
updates are a handful of elementwise operations on (K, P) instead of one call per parameter
tensor per seed.  The backward pass is written out (a ReLU MLP's gradients are three lines per
layer): on these tiny networks autograd's bookkeeping costs more than the arithmetic
(docs/deep.md, "Kernels", has the measurements against autograd and `torch.func.vmap`).

`StackedQ.update` is one gradient step of SB3's `DQN.train` for every seed: the TD target from
the target network, Huber loss (mean over the batch), per-seed gradient-norm clipping as
`clip_grad_norm_` does it, then Adam as `torch.optim.Adam` with SB3's defaults.  Seeds never
mix: every operation is either per seed (bmm over the seed axis) or elementwise, which is what
lets seed k of a batch of K equal seed k alone (tests/rl/deep/test_stacked.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch

Tensor = torch.Tensor


@dataclass(frozen=True)
class Layout:
    """Where each layer's weight (in, out) and bias (out,) sit in a seed's flat parameters."""

    sizes: tuple[int, ...]  # input, hidden..., output

    @property
    def n_params(self) -> int:
        return sum(i * o + o for i, o in zip(self.sizes[:-1], self.sizes[1:], strict=True))

    def slices(self) -> list[tuple[tuple[int, int], tuple[int, int]]]:
        """Per layer: ((weight start, end), (bias start, end)) in the flat row."""
        out, at = [], 0
        for i, o in zip(self.sizes[:-1], self.sizes[1:], strict=True):
            out.append(((at, at + i * o), (at + i * o, at + i * o + o)))
            at += i * o + o
        return out

    def views(self, flat: Tensor) -> list[tuple[Tensor, Tensor]]:
        """(weight (K, in, out), bias (K, 1, out)) views of a (K, P) tensor."""
        k = flat.shape[0]
        return [(flat[:, w0:w1].view(k, i, o), flat[:, b0:b1].view(k, 1, o))
                for ((w0, w1), (b0, b1)), i, o in
                zip(self.slices(), self.sizes[:-1], self.sizes[1:], strict=True)]


@dataclass(frozen=True)
class UpdateConfig:
    """SB3 DQN's update settings (`DQN` defaults where the presets do not say)."""

    gamma: float = 0.99
    learning_rate: float = 1e-4
    max_grad_norm: float = 10.0
    adam_betas: tuple[float, float] = (0.9, 0.999)
    adam_eps: float = 1e-8  # torch.optim.Adam's default; SB3's DQN passes no optimizer kwargs
    tau: float = 1.0
    # Double DQN (van Hasselt et al. 2016): the online network picks a', the target network
    # values it.  Not in SB3's DQN, so off by default (the SB3-equivalence tests pin that)
    double_q: bool = False


def init_params(layout: Layout, seeds: list[int], dtype: torch.dtype = torch.float32,
                stream: int = 0) -> Tensor:
    """(K, P) parameters, seed k drawn from its own generator as `nn.Linear` draws them.

    nn.Linear's default init (kaiming_uniform with a = sqrt(5)) is U(-1/sqrt(in), 1/sqrt(in))
    for weights and biases; drawing per seed keeps a seed's network independent of K.
    `stream` > 0 keys a second network of the same seed (the policy over options) to its own
    generator, derived from (seed, stream); stream 0 is the seed itself.
    """
    rows = []
    for s in seeds:
        g = torch.Generator().manual_seed(_generator_seed(int(s), stream))
        parts = []
        for i, o in zip(layout.sizes[:-1], layout.sizes[1:], strict=True):
            bound = 1.0 / math.sqrt(i)
            parts.append(torch.empty(i * o + o, dtype=torch.float64).uniform_(
                -bound, bound, generator=g))
        rows.append(torch.cat(parts))
    return torch.stack(rows).to(dtype)


def _generator_seed(seed: int, stream: int) -> int:
    if stream == 0:
        return seed
    return int(np.random.SeedSequence([seed, stream]).generate_state(1, np.uint64)[0] >> 1)


class StackedQ:
    """Online and target Q-networks of K seeds, Adam state, and SB3's gradient step."""

    def __init__(self, layout: Layout, params: Tensor, cfg: UpdateConfig,
                 device: torch.device | str = "cpu"):
        self.layout, self.cfg = layout, cfg
        self.params = params.to(device).contiguous()
        self.target = self.params.clone()
        self.m = torch.zeros_like(self.params)
        self.v = torch.zeros_like(self.params)
        self.grad = torch.zeros_like(self.params)
        self.steps = 0  # Adam steps taken (every seed steps together)
        # per-seed Adam steps, for updates that leave some seeds out (`update(active=...)`)
        self.seed_steps = torch.zeros(params.shape[0], dtype=torch.int64, device=device)
        self.w = layout.views(self.params)
        self.w_target = layout.views(self.target)
        self.g = layout.views(self.grad)
        self.last_delta = torch.zeros(params.shape[0], 1)
        self.last_grad_norm = torch.zeros(params.shape[0])  # before clipping

    @property
    def k(self) -> int:
        return int(self.params.shape[0])

    # -- forward ------------------------------------------------------------------------------
    @staticmethod
    def forward(weights: list[tuple[Tensor, Tensor]], x: Tensor,
                keep: list[Tensor] | None = None) -> Tensor:
        """Q-values (K, B, A) of inputs (K, B, D); `keep` collects each layer's input."""
        h = x
        last = len(weights) - 1
        for j, (w, b) in enumerate(weights):
            if keep is not None:
                keep.append(h)
            h = torch.baddbmm(b, h, w)
            if j < last:
                h = torch.relu(h)
        return h

    def q_values(self, x: Tensor) -> Tensor:
        with torch.no_grad():
            return self.forward(self.w, x)

    def greedy(self, x: Tensor) -> Tensor:
        """argmax_a Q(x, a) per seed and row (first maximum on ties, as SB3's predict)."""
        return self.q_values(x).argmax(dim=2)

    # -- one gradient step --------------------------------------------------------------------
    def td_target(self, reward: Tensor, next_obs: Tensor, done: Tensor,
                  discount: Tensor | None = None) -> Tensor:
        """r + (1 - done) γ max_a' Q_target(s', a'), per seed and row (K, B); with `double_q`
        r + (1 - done) γ Q_target(s', argmax_a' Q(s', a')).  `discount` (K, B) replaces γ by
        each row's own γ^m (rows spanning m env steps: action repeat, n-step returns)."""
        q_target = self.forward(self.w_target, next_obs)
        if self.cfg.double_q:
            best = self.forward(self.w, next_obs).argmax(dim=2, keepdim=True)
            next_q = q_target.gather(2, best).squeeze(2)
        else:
            next_q = q_target.amax(dim=2)
        gamma = self.cfg.gamma if discount is None else discount
        return reward + (1.0 - done) * gamma * next_q

    def backward(self, keep: list[Tensor], dq: Tensor) -> None:
        """Gradients of every layer into `self.grad` from dLoss/dQ (K, B, A)."""
        g = dq
        for j in range(len(self.w) - 1, -1, -1):
            w, _ = self.w[j]
            gw, gb = self.g[j]
            x = keep[j]
            torch.bmm(x.transpose(1, 2), g, out=gw)
            torch.sum(g, dim=1, keepdim=True, out=gb)
            if j > 0:  # x is the previous layer's ReLU output: its gradient passes where x > 0
                g = torch.ops.aten.threshold_backward(torch.bmm(g, w.transpose(1, 2)), x, 0.0)

    def update(self, obs: Tensor, action: Tensor, reward: Tensor, next_obs: Tensor,
               done: Tensor, active: Tensor | None = None,
               discount: Tensor | None = None) -> None:
        """One SB3 `DQN.train` gradient step for every seed; batches are (K, B, ...).

        `active` (K,) bool: only those seeds step (the others' batches are ignored), each with
        its own Adam step count; None: every seed steps, on the shared count.  `discount`
        (K, B): the rows' bootstrap discounts (`td_target`).
        """
        target = self.td_target(reward, next_obs, done, discount)
        keep: list[Tensor] = []
        q = self.forward(self.w, obs, keep)
        idx = action.unsqueeze(2)
        delta = q.gather(2, idx).squeeze(2) - target
        # smooth_l1 (β = 1): loss δ²/2 or |δ| - 1/2, mean over the batch; its gradient:
        b = obs.shape[1]
        dl = delta.clamp(-1.0, 1.0) / b
        self.last_delta = delta  # the loss is a diagnostic: computed when asked (`last_loss`)
        dq = torch.zeros_like(q).scatter_(2, idx, dl.unsqueeze(2))
        self.backward(keep, dq)
        self.clip_and_step(active)

    @property
    def last_loss(self) -> Tensor:
        """Each seed's Huber loss (mean over the batch) of the last update."""
        d = self.last_delta
        absd = d.abs()
        return torch.where(absd < 1.0, 0.5 * d * d, absd - 0.5).mean(dim=1)

    def clip_and_step(self, active: Tensor | None = None) -> None:
        """clip_grad_norm_ per seed (coefficient max/(norm + 1e-6), at most 1), then Adam."""
        c = self.cfg
        norm = torch.linalg.vector_norm(self.grad, dim=1, keepdim=True)
        self.last_grad_norm = norm[:, 0]
        self.grad.mul_(torch.clamp(c.max_grad_norm / (norm + 1e-6), max=1.0))
        if active is not None:
            self.masked_adam(active)
            return
        b1, b2 = c.adam_betas
        self.steps += 1
        self.m.lerp_(self.grad, 1 - b1)
        self.v.mul_(b2).addcmul_(self.grad, self.grad, value=1 - b2)
        bc1 = 1 - b1 ** self.steps
        bc2_sqrt = math.sqrt(1 - b2 ** self.steps)
        denom = (self.v.sqrt() / bc2_sqrt).add_(c.adam_eps)
        self.params.addcdiv_(self.m, denom, value=-c.learning_rate / bc1)

    def masked_adam(self, active: Tensor) -> None:
        """`torch.optim.Adam`'s step for the `active` seeds, each on its own step count.

        The bias corrections are computed per seed in float64 and rounded to float32 as
        torch's Adam rounds its Python scalars; inactive seeds keep parameters and moments.
        """
        c = self.cfg
        b1, b2 = c.adam_betas
        a = active.to(self.params.device)[:, None]
        self.seed_steps += a[:, 0].to(torch.int64)
        steps = self.seed_steps.clamp(min=1).to(torch.float64)[:, None]
        neg_step = (-c.learning_rate / (1 - b1 ** steps)).to(self.params.dtype)
        bc2_sqrt = torch.sqrt(1 - b2 ** steps).to(self.params.dtype)
        m = self.m.lerp(self.grad, 1 - b1)
        v = self.v.mul(b2).addcmul_(self.grad, self.grad, value=1 - b2)
        denom = (v.sqrt() / bc2_sqrt).add_(c.adam_eps)
        new = torch.addcdiv(self.params, m * neg_step, denom)
        self.m.copy_(torch.where(a, m, self.m))
        self.v.copy_(torch.where(a, v, self.v))
        self.params.copy_(torch.where(a, new, self.params))

    def sync_target(self) -> None:
        """SB3's `polyak_update(q_net, q_net_target, tau)` for every seed."""
        if self.cfg.tau == 1.0:
            self.target.copy_(self.params)
        else:
            self.target.mul_(1 - self.cfg.tau).add_(self.params, alpha=self.cfg.tau)


__all__ = ["Layout", "StackedQ", "UpdateConfig", "init_params"]
