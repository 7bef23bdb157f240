"""HCRA-DQN and HRM-DQN in the deep lockstep trainer: K seeds of Algorithm 6 at once.

The SB3 path (`hierarchical`) keeps two SB3 DQNs per seed; this module keeps them for K seeds
as two `StackedQ`s, following the SB3 path piece by piece:

* the option network is *one network per seed for all options*, Q(s, a, τ), as the SB3 path's
  option-level DQN: its input is `OptionEncoder`'s layout (ground observation, one-hot source
  and target state of τ, counters, τ's target counters; `OptionInputs`), one row of the flat
  parameter tensor per seed;
* the options are the SB3 path's `OptionSpace` (built on `cra_lang.rl.options`, the one
  option-building module): configurations (HCRA) or machine states (HRM) as nodes;
* its replay rows are the SB3 path's `OptionGenerator` rows, batched (`OptionRows`): every
  option of every counterfactual source of `BatchedRows`, rewarded by `options.option_reward`;
* the policy over options is a second `StackedQ` per seed over product observations with one
  output per slot (slot j is the node's (j mod n)-th option), fed SMDP transitions (start
  observation, slot, discounted option return, end observation, terminal) in per-seed rings
  (`SMDPReplay`); it follows the option network's env-step clock as `Controller.on_env_step`
  does (target copy, ε, β gradient steps every `train_freq` steps), but trains a seed only once
  its ring holds a transition — so each seed keeps its own Adam step count
  (`StackedQ.update(active=...)`).

Seed k's randomness comes from generators keyed by k only: the option network's as in
`lockstep` (init `seed`, streams [seed, 1], [seed, 2]); the policy over options' init from
(seed, 3) and its streams [seed, 3] (one ε draw and one slot draw per env step, used when the
seed chooses) and [seed, 4] (batch sampling).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
import torch

from cra_lang.machine.machine import Machine
from cra_lang.rl.deep.hierarchical import OptionSpace
from cra_lang.rl.deep.lockstep_agent import (
    DeepLockstep,
    SeedStreams,
    epsilon,
    plan,
    update_config,
)
from cra_lang.rl.deep.replay import CounterColumns, encode_product
from cra_lang.rl.deep.rows import BatchedRows, Rows
from cra_lang.rl.deep.stacked import Layout, StackedQ, UpdateConfig, init_params
from cra_lang.rl.encoding import CounterCode
from cra_lang.rl.options import option_reward
from cra_lang.rl.presets import DeepHyper
from cra_lang.rl.product import CRAEnv
from cra_lang.rl.registry import DeepAlgo

HIGH_STREAM = 3  # init and exploration stream key of the policy over options; sampling: 4


class OptionInputs:
    """Option-network inputs on the device, `hierarchical.OptionEncoder`'s layout.

    Called as a replay encoder: (ground, option ids, counters) -> (ground, one-hot source and
    target state of the option, counters / scale, the option's target counters / scale), or
    with `code` both counter parts as its one-hot / thermometer columns.
    """

    def __init__(self, options: OptionSpace, n_states: int, n_counters: int, scale: float,
                 device: torch.device, code: CounterCode | None = None):
        n = len(options)
        onehot = np.zeros((max(n, 1), 2 * n_states), dtype=np.float32)
        onehot[np.arange(n), options.src_state] = 1.0
        onehot[np.arange(n), n_states + options.dst_state] = 1.0
        self.states = torch.as_tensor(onehot, device=device)
        width = n_counters if code is None else code.width
        dst_c = np.zeros((max(n, 1), width), dtype=np.float32)
        if code is None:
            dst_c[:n] = options.dst_counters / scale  # float64 division, as OptionEncoder's
        elif n:
            dst_c[:n] = code.encode(options.dst_counters)
        self.dst_c = torch.as_tensor(dst_c, device=device)
        self.columns = None if code is None else CounterColumns(code, device)
        self.scale, self.k = np.float32(scale), n_counters
        self.dim = 2 * n_states + 2 * width

    def __call__(self, ground: torch.Tensor, opt: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
        parts = [ground, self.states[opt]]
        if self.k and self.columns is not None:
            parts += [self.columns(c), self.dst_c[opt]]
        elif self.k:
            parts += [c.to(torch.float32) / self.scale, self.dst_c[opt]]
        return torch.cat(parts, dim=-1)


class OptionRows:
    """`hierarchical.OptionGenerator` for K environments: every option of every source row.

    The sources and their outcomes are `BatchedRows`' (HCRA: the live reachable
    configurations; HRM: every live state at the real counters); each source node's options
    are the same every step, so the expansion into (row, option) pairs is made once.  Rows
    keep the option id in the state columns (`OptionInputs` encodes them).
    """

    def __init__(self, algo: DeepAlgo, machine: Machine, env: CRAEnv, options: OptionSpace,
                 propositions: tuple[str, ...], hyper: DeepHyper):
        self.base = BatchedRows(replace(algo, shaping=False), machine, env.configs,
                                propositions, hyper.gamma, hyper.omega)
        self.env, self.options = env, options
        self.r_plus, self.r_minus = hyper.r_plus, hyper.r_minus
        u0, c0 = machine.initial()
        su, sc = self.base.sources(np.array([u0]), np.asarray(c0, dtype=np.int64)[None])
        self.src_nodes = options.node_of(env, su[0], sc[0])
        self.rows, self.opts = options.expand(self.src_nodes)
        self.dst = options.dst[self.opts]
        self.n = max(1, int(self.rows.size))

    def label_of(self, masks: np.ndarray) -> np.ndarray:
        return self.base.label_of(masks)

    def node_of(self, u: np.ndarray, c: np.ndarray) -> np.ndarray:
        """Node ids (configuration ids or states) of configurations of any leading shape."""
        shape = u.shape
        nodes = self.options.node_of(self.env, u.reshape(-1), c.reshape(u.size, -1))
        return nodes.reshape(shape)

    def __call__(self, u: np.ndarray, c: np.ndarray, labels: np.ndarray,
                 feats: dict[str, np.ndarray] | None, ground_term: np.ndarray) -> Rows:
        b = self.base(u, c, labels, feats)
        rows, kk = self.rows, u.shape[0]
        nxt = self.node_of(b.dst_u, b.dst_c)[:, rows]
        r, ended = option_reward(b.reward[:, rows], self.src_nodes[rows][None], nxt,
                                 self.dst[None], self.r_plus, self.r_minus)
        opts = np.broadcast_to(self.opts, (kk, rows.size))
        return Rows(opts, b.src_c[:, rows], opts, b.dst_c[:, rows], r,
                    ended | np.asarray(ground_term, dtype=bool)[:, None])


class SMDPReplay:
    """Per-seed rings of the policy over options' SMDP transitions (numpy, sampled to device).

    Seeds end options at different steps, so each ring has its own position and size.  Rows
    are SB3's: done is the terminal flag (SB3 trains on done·(1 − timeout)).
    """

    def __init__(self, k: int, capacity: int, ground_dim: int, n_states: int, n_counters: int,
                 scale: float, device: torch.device, columns: CounterColumns | None = None):
        self.k, self.cap = k, max(1, int(capacity))
        self.cols = {name: np.zeros((k, self.cap, *shape), dtype=dt) for name, shape, dt in (
            ("ground", (ground_dim,), np.float32), ("u", (), np.int64),
            ("c", (n_counters,), np.int64), ("slot", (), np.int64), ("reward", (), np.float32),
            ("next_ground", (ground_dim,), np.float32), ("next_u", (), np.int64),
            ("next_c", (n_counters,), np.int64), ("done", (), np.float32))}
        self.pos = np.zeros(k, dtype=np.int64)
        self.count = np.zeros(k, dtype=np.int64)
        self.eye = torch.eye(n_states, dtype=torch.float32, device=device)
        self.scale, self.device = float(scale), device
        self.columns = columns  # counter_encoding's columns (None: counters / scale)

    def sizes(self) -> np.ndarray:
        return np.minimum(self.count, self.cap)

    def add(self, mask: np.ndarray, **values: np.ndarray) -> None:
        """One transition for every seed in `mask`; `values` are (K, ...) per column."""
        lanes = np.flatnonzero(mask)
        if lanes.size == 0:
            return
        p = self.pos[lanes]
        for name, v in values.items():
            self.cols[name][lanes, p] = np.asarray(v)[lanes]
        self.pos[lanes] = (p + 1) % self.cap
        self.count[lanes] += 1

    def sample(self, index: np.ndarray) -> tuple[torch.Tensor, ...]:
        """(obs, slot, reward, next_obs, done) of rows `index` (K, B), each seed's own ring."""
        lane = np.arange(self.k)[:, None]

        def col(name: str) -> torch.Tensor:
            return torch.as_tensor(self.cols[name][lane, index], device=self.device)

        obs = encode_product(col("ground"), col("u"), col("c"), self.eye, self.scale,
                             self.columns)
        nxt = encode_product(col("next_ground"), col("next_u"), col("next_c"), self.eye,
                             self.scale, self.columns)
        return obs, col("slot"), col("reward"), nxt, col("done")


class OptionLockstep(DeepLockstep):
    """K seeds of HCRA-DQN or HRM-DQN (see the module doc); `lockstep.run` drives it."""

    def __init__(self, algo: DeepAlgo, machine: Machine, gen_env: CRAEnv, scale: float,
                 env_id: str, env_kwargs: dict[str, Any], hyper: DeepHyper,
                 seeds: Sequence[int], steps: int, device: torch.device):
        k = self._start(algo, machine, hyper, seeds, steps, env_id, env_kwargs, device)
        self.options = OptionSpace(gen_env, "configs" if algo.counterfactuals == "configs"
                                   else "states")
        g, ns, nk = self.env.obs_dim, machine.num_states, machine.num_counters
        self.inputs = OptionInputs(self.options, ns, nk, scale, device, self.code)
        self._buffers(OptionRows(algo, machine, gen_env, self.options, self.env.propositions,
                                 hyper), k, scale, encoder=self.inputs)
        cfg = update_config(hyper)
        low = Layout((g + self.inputs.dim, *hyper.net_arch, self.env.n_actions))
        self.q = StackedQ(low, init_params(low, self.seeds), cfg, device)
        self.streams = SeedStreams(self.seeds, self.plan.batch)
        self.high = HighLevel(self, g, scale, cfg)
        self.n_opts = len(self.options)

    # -- the option network sees the active option ---------------------------------------------
    def act(self, obs: np.ndarray, u: np.ndarray, c: np.ndarray, t: int) -> np.ndarray:
        return super().act(obs, np.maximum(self.high.opt, 0), c, t)

    def store(self, obs: np.ndarray, actions: np.ndarray, nxt: np.ndarray, u: np.ndarray,
              c: np.ndarray, labels: np.ndarray, feats: dict[str, np.ndarray] | None,
              ground_term: np.ndarray) -> None:
        self.replay.add(obs, actions, nxt, self.gen(u, c, labels, feats, ground_term))

    def advance(self, nxt: np.ndarray, nu: np.ndarray, nc: np.ndarray, reward: np.ndarray,
                term: np.ndarray, trunc: np.ndarray) -> None:
        self.high.advance(nxt, nu, nc, reward, term, trunc)

    def begin(self, obs: np.ndarray, u: np.ndarray, c: np.ndarray, mask: np.ndarray) -> None:
        self.high.begin(obs, u, c, mask)

    def after_step(self, t: int) -> None:
        self.high.after_step(t)
        super().after_step(t)

    def option_of(self, node: np.ndarray, slot: np.ndarray) -> np.ndarray:
        """`Options.option` batched: the node's (slot mod count)-th option, -1 if none."""
        o = self.options
        safe = np.maximum(node, 0)
        cnt = np.where(node >= 0, o.count[safe], 0)
        return np.where(cnt > 0, o.start[safe] + slot % np.maximum(cnt, 1), -1)

    def greedy_policy(self, episodes: int) -> Callable[[np.ndarray, np.ndarray, np.ndarray],
                                                       np.ndarray]:
        """Greedy options and actions: a new option whenever a lane's node changes."""
        k, high = len(self.seeds), self.high
        node = np.full(k * episodes, -2, dtype=np.int64)
        opt = np.zeros(k * episodes, dtype=np.int64)

        def act(obs: np.ndarray, u: np.ndarray, c: np.ndarray) -> np.ndarray:
            now = self.gen.node_of(u, c)
            changed = now != node
            if changed.any():
                slot = high.greedy(obs.reshape(k, episodes, -1), u.reshape(k, episodes),
                                   c.reshape(k, episodes, -1)).reshape(-1)
                opt[changed] = self.option_of(now, slot)[changed]
                node[changed] = now[changed]
            x = self.encode(obs.reshape(k, episodes, -1),
                            np.maximum(opt, 0).reshape(k, episodes), c.reshape(k, episodes, -1))
            return self.q.greedy(x).reshape(-1).cpu().numpy()
        return act


class HighLevel:
    """The policy over options of K seeds: `hierarchical.Controller` + `OptionsEnv`'s SMDP."""

    def __init__(self, agent: OptionLockstep, g: int, scale: float, cfg: UpdateConfig):
        self.agent, h, k = agent, agent.hyper, len(agent.seeds)
        m = agent.machine
        self.n_slots = agent.options.max_slots
        # `build_hierarchical`'s high_kw: |U|-scaled batch, β, one row per SMDP transition
        self.plan = plan(agent.algo, m, h, agent.steps, 1)
        self.replay = SMDPReplay(k, self.plan.buffer_rows, g, m.num_states, m.num_counters,
                                 scale, agent.device, agent.columns)
        layout = Layout((g + m.num_states + agent.counter_width, *h.net_arch, self.n_slots))
        self.q = StackedQ(layout, init_params(layout, agent.seeds, stream=HIGH_STREAM), cfg,
                          agent.device)
        self.streams = SeedStreams(agent.seeds, self.plan.batch, (HIGH_STREAM, HIGH_STREAM + 1))
        self.eps, self.clock, self.updates, self.started = 1.0, 0, 0, False
        self.draw = np.zeros((k, 2))
        self.slot = np.zeros(k, dtype=np.int64)
        self.node = np.zeros(k, dtype=np.int64)
        self.opt = np.zeros(k, dtype=np.int64)
        self.start = {"ground": np.zeros((k, g), np.float32), "u": np.zeros(k, np.int64),
                      "c": np.zeros((k, m.num_counters), np.int64)}
        self.ret, self.disc = np.zeros(k), np.ones(k)

    def greedy(self, obs: np.ndarray, u: np.ndarray, c: np.ndarray) -> np.ndarray:
        """Greedy slots of (K, n, ...) configurations."""
        a = self.agent
        x = encode_product(*(torch.as_tensor(v, device=a.device) for v in (obs, u, c)),
                           self.replay.eye, self.replay.scale, self.replay.columns)
        return self.q.greedy(x).cpu().numpy()

    def choose(self, obs: np.ndarray, u: np.ndarray, c: np.ndarray, mask: np.ndarray) -> None:
        """`Controller.choose` for the seeds in `mask`: random before learning_starts, else
        ε-greedy; starts their options' SMDP bookkeeping."""
        if not mask.any():
            return
        rand = np.minimum((self.draw[:, 1] * self.n_slots).astype(np.int64), self.n_slots - 1)
        slot = rand
        if self.clock >= self.agent.hyper.learning_starts:
            greedy = self.greedy(obs[:, None], u[:, None], c[:, None, :])[:, 0]
            slot = np.where(self.draw[:, 0] < self.eps, rand, greedy)
        node = self.agent.gen.node_of(u, c)
        self.slot[mask], self.node[mask] = slot[mask], node[mask]
        self.opt[mask] = self.agent.option_of(node, slot)[mask]
        for name, v in (("ground", obs), ("u", u), ("c", c)):
            self.start[name][mask] = v[mask]
        self.ret[mask], self.disc[mask] = 0.0, 1.0

    def begin(self, obs: np.ndarray, u: np.ndarray, c: np.ndarray, mask: np.ndarray) -> None:
        if not self.started:  # the first reset draws its own; later ones use the step's
            self.draw, self.started = self.streams.exploration(), True
        self.choose(obs, u, c, mask)

    def advance(self, nxt: np.ndarray, nu: np.ndarray, nc: np.ndarray, reward: np.ndarray,
                term: np.ndarray, trunc: np.ndarray) -> None:
        """`OptionsEnv.step`'s bookkeeping: discounted option return, SMDP end, next option."""
        self.draw = self.streams.exploration()
        self.ret += self.disc * reward
        self.disc *= self.agent.hyper.gamma
        node = self.agent.gen.node_of(nu, nc)
        over = term | trunc
        ended = (node != self.node) | over
        self.replay.add(ended, ground=self.start["ground"], u=self.start["u"],
                        c=self.start["c"], slot=self.slot, reward=self.ret, next_ground=nxt,
                        next_u=nu, next_c=nc, done=term)
        self.choose(nxt, nu, nc, ended & ~over)

    def after_step(self, t: int) -> None:
        """`Controller.on_env_step` after env step t: target copy, ε, β gradient steps."""
        h = self.agent.hyper
        self.clock = t
        if t % max(h.target_update_interval, 1) == 0:
            self.q.sync_target()
        self.eps = epsilon(h, t, self.agent.steps)
        if t > h.learning_starts and t % h.train_freq == 0:
            self.train()

    def train(self) -> None:
        """Gradient steps for the seeds whose ring holds a transition (SB3: size() > 0)."""
        sizes = self.replay.sizes()
        active = sizes > 0
        if not active.any():
            return
        mask = torch.as_tensor(active, device=self.agent.device)
        for _ in range(self.plan.gradient_steps):
            idx = np.zeros((sizes.size, self.plan.batch), dtype=np.int64)
            for i in np.flatnonzero(active):
                idx[i] = self.streams.sample[i].integers(0, sizes[i], self.plan.batch)
            self.q.update(*self.replay.sample(idx), active=mask)
            self.updates += 1


__all__ = ["HighLevel", "OptionInputs", "OptionLockstep", "OptionRows", "SMDPReplay"]
