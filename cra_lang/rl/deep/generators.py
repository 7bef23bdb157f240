"""Counterfactual experience generators for the deep buffer, one per variant of `variants`.

A generator turns one real env step into replay rows (`buffer.Generator`): CDQN's is the product
env's own `counterfactual_experience` (every reachable configuration), CRM-DQN's is
`StateGenerator` (every machine state at the real counters), and +RS wraps either in `Shaped`.
"""

from __future__ import annotations

import numpy as np

from cra_lang.analysis.potentials import Potential
from cra_lang.analysis.trap_state import DEFAULT_PENALTY
from cra_lang.machine.counterfactual import counterfactual_outcomes
from cra_lang.machine.machine import Machine
from cra_lang.rl.deep.buffer import Experience, Generator
from cra_lang.rl.deep.env import Decoder
from cra_lang.rl.deep.variants import DeepAlgo
from cra_lang.rl.presets import DeepHyper
from cra_lang.rl.product import CRAEnv
from cra_lang.rl.shaping import potential


class StatesAt:
    """The configuration set {<u, c_t> : u non-terminal} for the real counters c_t (CRM).

    A fixed set for one step, as `counterfactual_outcomes` ranges over; successors have no id.
    """

    def __init__(self, machine: Machine, counters: np.ndarray):
        live = np.flatnonzero(~machine.terminal)
        self.machine = machine
        self.states = live
        self.counters = np.repeat(np.asarray(counters, dtype=np.int64).reshape(1, -1),
                                  live.size, axis=0)

    def __len__(self) -> int:
        return int(self.states.size)

    def live_ids(self) -> np.ndarray:
        return np.arange(self.states.size)

    def ids_of(self, states: np.ndarray, counters: np.ndarray) -> np.ndarray:
        return np.full(np.asarray(states).shape, -1, dtype=np.int64)


class StateGenerator:
    """CRM's counterfactuals: every machine state at the real counter values (Algorithm 3).

    The outcomes come from `counterfactual_outcomes` (one batched step) over `StatesAt`; the
    real counters are read back from the product observation.
    """

    def __init__(self, env: CRAEnv):
        self.env = env
        self.decode = Decoder.of(env)

    def __call__(self, obs, action, next_obs, info) -> Experience:
        env = self.env
        _, c = self.decode(obs)
        label, feats = env.step_label(info), env.step_features(info)
        out = counterfactual_outcomes(env.machine, StatesAt(env.machine, c[0]), label, feats)
        o = env.encode(env.ground_part(obs), out.states, out.counters)
        o_next = env.encode(env.ground_part(next_obs), out.next_states, out.next_counters)
        actions = np.repeat(np.asarray(action)[None], len(out), axis=0)
        terminal = out.terminal | bool(info.get("ground_terminated", False))
        return o, actions, out.rewards, o_next, terminal


class Shaped:
    """RS-CRA: a generator whose rewards become r + γΦ(u', c') − Φ(u, c) (Section 6.4.2).

    The shaping term is `Potential.shaping`, the one every learner uses; Φ is 0 on terminal
    configurations, so shaping leaves episodic optimal policies unchanged.
    """

    def __init__(self, generator: Generator, phi: Potential, gamma: float, decoder: Decoder):
        self.generator, self.phi, self.gamma, self.decode = generator, phi, gamma, decoder

    def __call__(self, obs, action, next_obs, info) -> Experience:
        o, a, r, o_next, term = self.generator(obs, action, next_obs, info)
        s, c = self.decode(o)
        s2, c2 = self.decode(o_next)
        return o, a, r + self.phi.shaping(s, c, s2, c2, self.gamma), o_next, term


def make_generator(algo: DeepAlgo, env: CRAEnv, preset: DeepHyper) -> Generator | None:
    """The buffer's generator for `algo` over the generator env `env` (None: real rows only).

    +RS takes the RS-CRA potential of the task machine with the default trap penalty; the
    network still learns on the task machine (the trap state only shapes Φ).
    """
    if algo.counterfactuals == "none":
        gen = None
    elif algo.counterfactuals == "states":
        gen = StateGenerator(env)
    else:
        gen = env.counterfactual_experience
    if algo.shaping:
        m = env.machine
        _, phi = potential("rs-cra", m, preset.gamma, preset.omega, DEFAULT_PENALTY, m.horizon)
        gen = Shaped(gen, phi, preset.gamma, Decoder.of(env))
    return gen


def rows_per_step(algo: DeepAlgo, env: CRAEnv) -> int:
    """Replay rows one env step adds: what sizes a buffer that never wraps."""
    if algo.counterfactuals == "none":
        return 1
    if algo.counterfactuals == "states":
        return int((~env.machine.terminal).sum())
    return max(1, len(env.configs.live_ids()))


__all__ = ["Shaped", "StateGenerator", "StatesAt", "make_generator", "rows_per_step"]
