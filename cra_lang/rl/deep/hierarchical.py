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
from cra_lang.rl.deep.dqn import dqn_kwargs
from cra_lang.rl.deep.env import Decoder, Products, vec_env
from cra_lang.rl.deep.evaluation import Evaluate, greedy_evaluator
from cra_lang.rl.deep.generators import StatesAt
from cra_lang.rl.options import Options, configuration_options, option_reward, state_options
from cra_lang.rl.presets import DeepHyper
from cra_lang.rl.product import CRAEnv
from cra_lang.rl.registry import DeepAlgo


class OptionSpace(Options):
    """Every option of the machine over the nodes of a product env (`cra_lang.rl.options`).

    `over` "configs": nodes are the reachable configurations (HCRA, Section 5.2's 𝒯 without
    self-loops, whose options could never terminate); "states": nodes are machine states (HRM).
    Each option also keeps its target's state and counters, which the option network sees.
    """

    def __init__(self, env: CRAEnv, over: str):
        m = env.machine
        self.over = over
        if over == "configs":
            cfg = env.configs
            n = len(cfg)
            src, dst, self.dst_state, self.dst_counters = configuration_options(
                m, cfg.states, cfg.counters, np.arange(n), cfg.ids_of)
        else:
            n = m.num_states
            src, dst = state_options(m)
            self.dst_state = dst
            self.dst_counters = np.zeros((dst.size, m.num_counters), np.int64)
        super().__init__(n)
        self.add(src, dst)
        self.src_state = cfg.states[src] if over == "configs" else src

    def node_of(self, env: CRAEnv, states: np.ndarray, counters: np.ndarray) -> np.ndarray:
        """Node ids of configurations: their configuration ids, or their machine states."""
        if self.over == "configs":
            return env.configs.ids_of(states, counters)
        return np.asarray(states, dtype=np.int64)

    def rows_per_step(self, env: CRAEnv) -> int:
        """Option rows one env step adds to the buffer (all options of all live nodes)."""
        if self.over == "configs":
            nodes = self.node_of(env, env.configs.states, env.configs.counters)
            return max(1, int(self.count[nodes].sum()))
        return max(1, len(self))


class OptionEncoder:
    """Option network input: ground obs, one-hot source and target states, counters (Appendix C)."""

    def __init__(self, env: CRAEnv, options: OptionSpace):
        self.env, self.options = env, options
        self.u, self.k = env.machine.num_states, env.machine.num_counters
        self.scale = env.counter_scale or 1.0
        self.code = env.counter_code  # one-hot / thermometer counter columns, or None
        self.width = self.k if self.code is None else self.code.width
        self.g = env.obs_dim - self.u - self.width
        self.dim = self.g + 2 * self.u + 2 * self.width
        self.space = spaces.Box(-np.inf, np.inf, shape=(self.dim,), dtype=np.float32)

    def __call__(self, ground: np.ndarray, opts: np.ndarray, counters: np.ndarray) -> np.ndarray:
        o = self.options
        n = opts.size
        out = np.zeros((n, self.dim), dtype=np.float32)
        out[:, :self.g] = np.asarray(ground, dtype=np.float32).reshape(-1, self.g)
        out[np.arange(n), self.g + o.src_state[opts]] = 1.0
        out[np.arange(n), self.g + self.u + o.dst_state[opts]] = 1.0
        base, w = self.g + 2 * self.u, self.width
        counters = np.asarray(counters).reshape(n, self.k)
        if self.code is not None:
            out[:, base:base + w] = self.code.encode(counters)
            out[:, base + w:] = self.code.encode(o.dst_counters[opts])
            return out
        out[:, base:base + self.k] = counters / self.scale
        out[:, base + self.k:] = o.dst_counters[opts] / self.scale
        return out


class OptionGenerator:
    """Counterfactual option experience of one env step, for every node and option (lines 15-19)."""

    def __init__(self, env: CRAEnv, options: OptionSpace, encoder: OptionEncoder,
                 r_plus: float, r_minus: float):
        self.env, self.options, self.encode = env, options, encoder
        self.r_plus, self.r_minus = r_plus, r_minus
        self.decode = Decoder.of(env)

    def __call__(self, obs, action, next_obs, info) -> Experience:
        env, o, enc = self.env, self.options, self.encode
        g, g_next = obs[:enc.g], next_obs[:enc.g]
        label, feats = env.step_label(info), env.step_features(info)
        if o.over == "configs":
            configs = env.configs
        else:
            base = enc.g + 2 * enc.u
            real_c = self.decode.counters(np.asarray(obs)[None, base:base + enc.width])[0]
            configs = StatesAt(env.machine, real_c)
        out = counterfactual_outcomes(env.machine, configs, label, feats)
        src = o.node_of(env, out.states, out.counters)
        nxt = o.node_of(env, out.next_states, out.next_counters)
        rows, opts = o.expand(src)
        # the sources are live, so a terminal successor is always a change of node
        r, ended = option_reward(out.rewards[rows], src[rows], nxt[rows], o.dst[opts],
                                 self.r_plus, self.r_minus)
        done = ended | bool(info.get("ground_terminated", False))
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
    """The policy over options: an SB3 DQN fed SMDP transitions by `OptionsEnv` (lines 26-35).

    SB3's `learn` cannot drive this network: it owns the env loop, while the high level's
    transitions are SMDP transitions that end inside the option network's env steps.  So the
    model is stepped through its public attributes instead: `num_timesteps`, the exploration
    schedule and rate, the target network (`polyak_update` of `q_net` into `q_net_target` every
    `target_update_interval` steps) and `train` — what DQN's own rollout step does.
    """

    def __init__(self, obs_space: spaces.Space, n_slots: int, kw: dict[str, Any],
                 gamma: float, seed: int):
        from stable_baselines3 import DQN
        from stable_baselines3.common.vec_env import DummyVecEnv

        self.gamma = gamma
        dummy = _SpaceEnv(obs_space, spaces.Discrete(n_slots))
        self.model = DQN("MlpPolicy", DummyVecEnv([lambda: dummy]), seed=seed, device="cpu",
                         replay_buffer_class=CounterfactualReplayBuffer, **kw)
        self.train_freq = int(kw["train_freq"])
        self.grad_steps = int(kw["gradient_steps"])
        self.batch = int(kw["batch_size"])
        self.starts = int(kw["learning_starts"])
        self.calls = 0  # env steps of the high level's clock

    def choose(self, obs_p: np.ndarray, greedy: bool) -> int:
        if not greedy and self.model.num_timesteps < self.starts:
            return int(np.random.randint(self.model.action_space.n))
        return int(self.model.predict(obs_p, deterministic=greedy)[0])

    def store(self, start, slot, ret, end, term, timeout) -> None:
        done = np.array([bool(term or timeout)])
        self.model.replay_buffer.extend_rows(start[None], end[None], np.array([[slot]]),
                                             np.array([ret]), done, np.array([bool(timeout)]))

    def on_env_step(self, progress_remaining: float) -> None:
        """One env step of the high level's clock: target updates, ε schedule, β updates.

        The learning rate is the preset's constant, so SB3's progress-driven learning-rate
        schedule (read inside `train`) needs no progress from here.
        """
        from stable_baselines3.common.utils import polyak_update

        m = self.model
        m.num_timesteps += 1
        self.calls += 1
        if self.calls % max(m.target_update_interval // m.n_envs, 1) == 0:
            polyak_update(m.q_net.parameters(), m.q_net_target.parameters(), m.tau)
            polyak_update(m.batch_norm_stats, m.batch_norm_stats_target, 1.0)
        m.exploration_rate = m.exploration_schedule(progress_remaining)
        m.logger.record("rollout/exploration_rate", m.exploration_rate)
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
                       seed: int, total_steps: int, env_kwargs: dict[str, Any] | None = None
                       ) -> tuple[Any, Evaluate, list]:
    """(option-level SB3 DQN, greedy evaluator, callbacks that drive the high level)."""
    from stable_baselines3 import DQN

    products = Products.of(env_id, machine, env_kwargs, preset.obs_normalize,
                           preset.counter_encoding)
    gen_env = products.make()
    options = OptionSpace(gen_env, "configs" if algo.counterfactuals == "configs" else "states")
    enc = OptionEncoder(gen_env, options)
    kw = dqn_kwargs(algo, preset, machine, total_steps, options.rows_per_step(gen_env))
    high_kw = dqn_kwargs(algo, preset, machine, total_steps, 1)
    high_kw["buffer_size"] = min(high_kw["buffer_size"], total_steps + 1)
    controller = Controller(gen_env.observation_space, options.max_slots, high_kw,
                            preset.gamma, seed)
    train_env = OptionsEnv(products.make(seed), options, enc, controller)
    eval_env = OptionsEnv(products.make(), options, enc, controller, greedy=True)
    gen = OptionGenerator(gen_env, options, enc, preset.r_plus, preset.r_minus)
    model = DQN("MlpPolicy", vec_env([lambda: train_env]), seed=seed, device="cpu",
                replay_buffer_class=CounterfactualReplayBuffer,
                replay_buffer_kwargs={"generator": gen}, **kw)
    controller.model.set_logger(_null_logger())
    evaluate = greedy_evaluator(model, eval_env, preset.eval_episodes, seed)
    return model, evaluate, [high_level_callback(controller, total_steps)]


def high_level_callback(controller: Controller, total_steps: int):
    """An SB3 callback that advances the policy over options with the option network's steps."""
    from stable_baselines3.common.callbacks import BaseCallback

    class HighLevel(BaseCallback):
        def _on_training_start(self) -> None:
            controller.model.set_logger(self.model.logger)

        def _on_step(self) -> bool:
            controller.on_env_step(1.0 - self.num_timesteps / max(1, total_steps))
            return True

    return HighLevel()


def _null_logger():
    from stable_baselines3.common.logger import configure

    return configure(None, [])


__all__ = ["Controller", "OptionGenerator", "OptionSpace", "OptionsEnv", "build_hierarchical"]
