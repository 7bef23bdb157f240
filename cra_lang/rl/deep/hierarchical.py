"""HCRA-DQN and HRM-DQN (Bester 2024, Section 5.4, Algorithm 6): options on two SB3 DQNs.

Algorithm 6 keeps two function approximators: one network for *all* options, Q(s, a, τ), and
one for the policy over options, Q̄(s, τ).  Here both are plain `stable_baselines3.DQN`:

* options: τ = (source node -> successor node), a node being a configuration <u, c> (HCRA) or a
  machine state u (HRM).  The option network sees the ground observation plus an encoding of τ
  and of the current counters; its buffer is the counterfactual buffer, with a generator that
  expands one batched machine step over every (node, option of that node) pair and pays
  r_τ = r_base + r⁺/r⁻ on leaving the source (Section 5.2);
* the policy over options sees the product observation and picks a slot; slot j means the
  node's (j mod n)-th option, so no action masking is needed.  Its SMDP transitions go to a
  plain (generator-less) counterfactual buffer and it trains β times per `train_freq` steps.

Departures, documented in docs/deep.md: the high-level target uses one γ per decision rather
than γ^{t+1} (SB3's DQN has a fixed discount); batches are scaled by |U| (non-terminal machine
states), not |O|, to keep the compute per step comparable with CDQN.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from cra_lang.machine.counterfactual import counterfactual_outcomes
from cra_lang.machine.machine import Machine
from cra_lang.rl.deep.buffer import CounterfactualReplayBuffer, Experience
from cra_lang.rl.deep.dqn import (
    Decoder,
    DeepAlgo,
    _StatesAt,
    counter_scale,
    dqn_kwargs,
    greedy_episodes,
    make_product,
    vec_env,
)
from cra_lang.rl.presets import DeepHyper
from cra_lang.rl.product import CRAEnv


class OptionSpace:
    """Every option of the machine, per node, as flat arrays (CSR) for batched expansion.

    `over` "configs": nodes are the reachable configurations (HCRA, Section 5.2's 𝒯 without
    self-loops, whose options could never terminate); "states": nodes are machine states (HRM).
    """

    def __init__(self, env: CRAEnv, over: str):
        m = env.machine
        self.machine, self.over = m, over
        labels = np.arange(m.num_labels)
        if over == "configs":
            states, counters = env.configs.states, env.configs.counters
        else:
            states = np.arange(m.num_states)
            counters = np.repeat(m.initial_counters.reshape(1, -1), m.num_states, axis=0)
        n = states.shape[0]
        src_rep = np.repeat(np.arange(n), labels.size)
        # the tables, not step_batch: successors only, no features to score rewards with
        lab = np.tile(labels, n)
        z = np.asarray(m.zero_pattern(counters[src_rep]), dtype=np.int64)
        ns = m.next_state[states[src_rep], lab, z]
        nc = counters[src_rep] + m.delta[states[src_rep], lab, z]
        if over == "configs":
            dst = env.configs.ids_of(ns, nc)
            dst_state = ns
            dst_counters = nc
        else:  # a state's successors under any label and any zero pattern of its counters
            src_rep = np.repeat(np.arange(n), labels.size * m.next_state.shape[2])
            dst = m.next_state.reshape(-1)
            dst_state, dst_counters = dst, np.zeros((dst.size, m.num_counters), np.int64)
        keep = (dst != src_rep) & (dst >= 0) & ~m.terminal[states[src_rep]]
        pairs, first = np.unique(np.stack([src_rep[keep], dst[keep]], 1), axis=0,
                                 return_index=True)
        self.src, self.dst = pairs[:, 0], pairs[:, 1]
        self.src_state = states[self.src]
        self.dst_state = dst_state[keep][first]
        self.dst_counters = dst_counters[keep][first]
        self.n_nodes = n
        self.count = np.bincount(self.src, minlength=n)
        self.ptr = np.concatenate([[0], np.cumsum(self.count)])
        self.max_slots = int(max(1, self.count.max()))
        self.node_states, self.node_counters = states, counters

    def __len__(self) -> int:
        return int(self.src.size)

    def node_of(self, env: CRAEnv, states: np.ndarray, counters: np.ndarray) -> np.ndarray:
        if self.over == "configs":
            return env.configs.ids_of(states, counters)
        return np.asarray(states, dtype=np.int64)

    def expand(self, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(row of `nodes` each option belongs to, option id) over all options of `nodes`."""
        nodes = np.asarray(nodes)
        cnt = np.where(nodes >= 0, self.count[np.maximum(nodes, 0)], 0)
        rows = np.repeat(np.arange(nodes.size), cnt)
        offs = np.arange(rows.size) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        return rows, self.ptr[nodes[rows]] + offs

    def option(self, node: int, slot: int) -> int:
        n = int(self.count[node])
        return int(self.ptr[node] + slot % n) if n else -1


class OptionEncoder:
    """Option network input: ground obs, one-hot source and target states, counters (Appendix C)."""

    def __init__(self, env: CRAEnv, options: OptionSpace):
        self.env, self.options = env, options
        self.u, self.k = env.machine.num_states, env.machine.num_counters
        self.scale = env.counter_scale or 1.0
        self.g = env.obs_dim - self.u - self.k
        self.dim = self.g + 2 * self.u + 2 * self.k
        self.space = spaces.Box(-np.inf, np.inf, shape=(self.dim,), dtype=np.float32)

    def __call__(self, ground: np.ndarray, opts: np.ndarray, counters: np.ndarray) -> np.ndarray:
        o = self.options
        n = opts.size
        out = np.zeros((n, self.dim), dtype=np.float32)
        out[:, :self.g] = np.asarray(ground, dtype=np.float32).reshape(-1, self.g)
        out[np.arange(n), self.g + o.src_state[opts]] = 1.0
        out[np.arange(n), self.g + self.u + o.dst_state[opts]] = 1.0
        base = self.g + 2 * self.u
        out[:, base:base + self.k] = np.asarray(counters).reshape(n, self.k) / self.scale
        out[:, base + self.k:] = o.dst_counters[opts] / self.scale
        return out


class OptionGenerator:
    """Counterfactual option experience of one env step, for every node and option (lines 15-19)."""

    def __init__(self, env: CRAEnv, options: OptionSpace, encoder: OptionEncoder,
                 r_plus: float, r_minus: float):
        self.env, self.options, self.encode = env, options, encoder
        self.r_plus, self.r_minus = r_plus, r_minus

    def __call__(self, obs, action, next_obs, info) -> Experience:
        env, o, enc = self.env, self.options, self.encode
        g, g_next = obs[:enc.g], next_obs[:enc.g]
        label, feats = env.step_label(info), env.step_features(info)
        if o.over == "configs":
            configs = env.configs
        else:
            base = enc.g + 2 * enc.u
            real_c = np.rint(obs[base:base + enc.k].astype(np.float64) * enc.scale)
            configs = _StatesAt(env.machine, real_c.astype(np.int64))
        out = counterfactual_outcomes(env.machine, configs, label, feats)
        src = o.node_of(env, out.states, out.counters)
        nxt = o.node_of(env, out.next_states, out.next_counters)
        rows, opts = o.expand(src)
        changed = (nxt[rows] != src[rows]) | out.terminal[rows]
        hit = changed & (nxt[rows] == o.dst[opts])
        r = out.rewards[rows] + np.where(hit, self.r_plus, np.where(changed, self.r_minus, 0.0))
        done = changed | bool(info.get("ground_terminated", False))
        x = enc(np.broadcast_to(g, (opts.size, enc.g)), opts, out.counters[rows])
        x_next = enc(np.broadcast_to(g_next, (opts.size, enc.g)), opts, out.next_counters[rows])
        act = np.repeat(np.asarray(action)[None], opts.size, axis=0)
        return x, act, r, x_next, done


class OptionsEnv(gym.Wrapper):
    """The product env seen by the option network: the policy over options lives inside.

    Each step it ends the active option when its node changes (or the episode ends), stores the
    SMDP transition for the high level (when `store`) and asks the high level for the next one.
    """

    def __init__(self, env: CRAEnv, options: OptionSpace, encoder: OptionEncoder,
                 controller: Controller, greedy: bool = False):
        super().__init__(env)
        self.product, self.options, self.encode = env, options, encoder
        self.controller, self.greedy = controller, greedy
        self.observation_space = encoder.space
        self.decode = Decoder.of(env)
        self._opt = -1

    def _choose(self, obs_p: np.ndarray) -> None:
        u, c = self.decode(obs_p)
        node = int(self.options.node_of(self.product, u, c)[0])
        slot = self.controller.choose(obs_p, self.greedy)
        self._start, self._slot, self._node = obs_p, slot, node
        self._opt = self.options.option(node, slot) if node >= 0 else -1
        self._ret, self._disc = 0.0, 1.0

    def _option_obs(self, obs_p: np.ndarray) -> np.ndarray:
        _, c = self.decode(obs_p)
        opt = np.array([max(self._opt, 0)])
        return self.encode(obs_p[:self.encode.g], opt, c)[0]

    def reset(self, **kwargs: Any):
        obs_p, info = self.product.reset(**kwargs)
        self._choose(obs_p)
        return self._option_obs(obs_p), info

    def step(self, action):
        obs_p, r, term, trunc, info = self.product.step(action)
        self._ret += self._disc * r
        self._disc *= self.controller.gamma
        u, c = self.decode(obs_p)
        node = int(self.options.node_of(self.product, u, c)[0])
        if node != self._node or term or trunc:
            if not self.greedy:
                self.controller.store(self._start, self._slot, self._ret, obs_p, term,
                                      trunc and not term)
            if not (term or trunc):
                self._choose(obs_p)
        return self._option_obs(obs_p), r, term, trunc, info


class Controller:
    """The policy over options: an SB3 DQN fed SMDP transitions by `OptionsEnv` (lines 26-35)."""

    def __init__(self, obs_space: spaces.Space, n_slots: int, kw: dict[str, Any],
                 gamma: float, seed: int):
        from stable_baselines3 import DQN
        from stable_baselines3.common.vec_env import DummyVecEnv

        self.gamma = gamma
        dummy = _SpaceEnv(obs_space, spaces.Discrete(n_slots))
        self.model = DQN("MlpPolicy", DummyVecEnv([lambda: dummy]), seed=seed, device="cpu",
                         replay_buffer_class=CounterfactualReplayBuffer, **kw)
        self.model._current_progress_remaining = 1.0
        self.train_freq = int(kw["train_freq"])
        self.grad_steps = int(kw["gradient_steps"])
        self.batch = int(kw["batch_size"])
        self.starts = int(kw["learning_starts"])

    def choose(self, obs_p: np.ndarray, greedy: bool) -> int:
        if not greedy and self.model.num_timesteps < self.starts:
            return int(np.random.randint(self.model.action_space.n))
        return int(self.model.predict(obs_p, deterministic=greedy)[0])

    def store(self, start, slot, ret, end, term, timeout) -> None:
        done = np.array([bool(term or timeout)])
        self.model.replay_buffer.extend_rows(start[None], end[None], np.array([[slot]]),
                                             np.array([ret]), done, np.array([bool(timeout)]))

    def on_env_step(self, progress_remaining: float) -> None:
        """One env step of the high level's clock: ε schedule, target updates, β updates."""
        m = self.model
        m.num_timesteps += 1
        m._current_progress_remaining = progress_remaining
        m._on_step()
        if (m.num_timesteps > self.starts and m.num_timesteps % self.train_freq == 0
                and m.replay_buffer.size() > 0):
            m.train(gradient_steps=self.grad_steps, batch_size=self.batch)


class _SpaceEnv(gym.Env):
    """Spaces only: SB3 needs an env to build the high-level DQN, which is never stepped."""

    def __init__(self, obs_space: spaces.Space, act_space: spaces.Space):
        self.observation_space, self.action_space = obs_space, act_space

    def reset(self, *, seed=None, options=None):  # pragma: no cover - never stepped
        return self.observation_space.sample(), {}

    def step(self, action):  # pragma: no cover - never stepped
        raise NotImplementedError


def build_hierarchical(algo: DeepAlgo, machine: Machine, env_id: str, preset: DeepHyper,
                       seed: int, total_steps: int, env_kwargs: dict[str, Any] | None = None):
    """(option-level SB3 DQN, greedy evaluator, callbacks that drive the high level)."""
    from stable_baselines3 import DQN
    from stable_baselines3.common.callbacks import BaseCallback

    over = "configs" if algo.counterfactuals == "configs" else "states"
    probe = make_product(env_id, machine, env_kwargs=env_kwargs)
    scale = counter_scale(machine, probe.configs)
    gen_env = make_product(env_id, machine, env_kwargs=env_kwargs, scale=scale)
    options = OptionSpace(gen_env, over)
    enc = OptionEncoder(gen_env, options)
    rows = int(options.count[options.node_of(gen_env, gen_env.configs.states,
                                             gen_env.configs.counters)].sum()) if over == \
        "configs" else len(options)
    kw = dqn_kwargs(algo, preset, machine, total_steps, max(1, rows))
    high_kw = dqn_kwargs(algo, preset, machine, total_steps, 1)
    high_kw["buffer_size"] = min(high_kw["buffer_size"], total_steps + 1)
    controller = Controller(gen_env.observation_space, options.max_slots, high_kw,
                            preset.gamma, seed)
    train_env = OptionsEnv(make_product(env_id, machine, seed, env_kwargs, scale), options,
                           enc, controller)
    eval_env = OptionsEnv(make_product(env_id, machine, None, env_kwargs, scale), options,
                          enc, controller, greedy=True)
    gen = OptionGenerator(gen_env, options, enc, preset.r_plus, preset.r_minus)
    model = DQN("MlpPolicy", vec_env([lambda: train_env]), seed=seed, device="cpu",
                replay_buffer_class=CounterfactualReplayBuffer,
                replay_buffer_kwargs={"generator": gen}, **kw)
    controller.model.set_logger(_null_logger())

    class HighLevel(BaseCallback):
        """Advances the policy over options with the option network's env steps."""

        def _on_training_start(self) -> None:
            controller.model.set_logger(self.model.logger)

        def _on_step(self) -> bool:
            controller.on_env_step(1.0 - self.num_timesteps / max(1, total_steps))
            return True

    def policy(obs: np.ndarray) -> int:
        return int(model.predict(obs, deterministic=True)[0])

    def evaluate() -> tuple[float, float, float]:
        return greedy_episodes(policy, eval_env, preset.eval_episodes, 10_000 + seed * 100)

    return model, evaluate, [HighLevel()]


def _null_logger():
    from stable_baselines3.common.logger import configure

    return configure(None, [])


__all__ = ["Controller", "OptionGenerator", "OptionSpace", "OptionsEnv", "build_hierarchical"]
