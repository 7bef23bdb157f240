"""The product MDP of a labelled environment and a CRA (the AAMDP of Definition 3).

`CRAEnv` wraps a ground environment that follows the `LabelledEnv` contract: every step it
reads `info["labels"]` (and `info["features"]` for reward terms), steps the machine, and returns
the machine's reward.  Observations follow Appendix C: the ground observation (one-hot for a
Discrete space, raw for a Box), then a one-hot of the machine state, then the counter values.

`encode` and `counterfactual_experience` turn the batched outcomes of
`cra_lang.machine.counterfactual` into product observations, so a replay buffer can take every
counterfactual transition of one ground step in one call (Algorithm 2 and CRM-style replay).
Labels are read by the one `cra_lang.rl.labels.LabelReader`.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from cra_lang.machine.counterfactual import (
    ConfigurationSet,
    configuration_set,
    counterfactual_outcomes,
)
from cra_lang.machine.machine import Machine
from cra_lang.rl.labels import LabelReader


class ProductError(ValueError):
    """The environment cannot drive the machine (missing propositions or features)."""


def as_machine(spec_or_machine: Machine | str | Path | Any) -> Machine:
    """A Machine from a Machine, a spec path or text, or a checked IR spec."""
    if isinstance(spec_or_machine, Machine):
        return spec_or_machine
    import cra_lang

    if isinstance(spec_or_machine, str | Path):
        return cra_lang.load_machine(spec_or_machine)
    return cra_lang.compile(spec_or_machine)


def reward_features(machine: Machine) -> set[str]:
    """Names of the features that the machine's reward terms read."""
    out: set[str] = set()
    for r in machine.rewards:
        if not r.is_constant:
            out |= r.term.features()
    return out


def check_compatible(env: gym.Env, machine: Machine) -> None:
    """Raise `ProductError` naming whatever the machine needs that the env does not provide."""
    ground = env.unwrapped
    props = getattr(ground, "propositions", None)
    if props is None:
        raise ProductError(f"{type(ground).__name__} declares no `propositions`; wrap a "
                           f"cra_lang.envs.LabelledEnv")
    missing = [p for p in machine.propositions if p not in props]
    if missing:
        raise ProductError(f"spec {machine.name!r} uses proposition(s) {', '.join(missing)} "
                           f"that {type(ground).__name__} never reports (it has: "
                           f"{', '.join(props) or 'none'})")
    env_feats: Mapping[str, tuple] = getattr(ground, "features", {}) or {}
    needed = sorted(reward_features(machine))
    lacking = [f for f in needed if f not in env_feats]
    if lacking:
        raise ProductError(f"reward terms of spec {machine.name!r} need feature(s) "
                           f"{', '.join(lacking)} that {type(ground).__name__} does not export "
                           f"(it has: {', '.join(sorted(env_feats)) or 'none'})")
    for name in needed:
        want = machine.features.get(name, (None,))[0]
        have = env_feats[name][0]
        if want is not None and have != want:
            raise ProductError(f"feature {name!r} has dimension {have} in "
                               f"{type(ground).__name__} but {want} in spec {machine.name!r}")
    env_exclusive = bool(getattr(ground, "exclusive", False))
    if machine.alphabet.exclusive and not env_exclusive:
        raise ProductError(f"spec {machine.name!r} declares its propositions exclusive, but "
                           f"{type(ground).__name__} may report several at once")
    if env_exclusive and not machine.alphabet.exclusive and len(machine.propositions) > 1:
        warnings.warn(f"{type(ground).__name__} reports at most one proposition per step; "
                      f"declaring them `exclusive` in spec {machine.name!r} shrinks the "
                      f"machine's tables from {machine.num_labels} to "
                      f"{len(machine.propositions) + 1} labels", stacklevel=3)


class CRAEnv(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """The AAMDP: ground env × machine configuration, rewarded and terminated by the machine.

    `counter_scale` divides counters in observations (e.g. by Γ) so networks see small numbers.
    `counter_code` (`cra_lang.rl.encoding.CounterCode`) replaces the scaled counters by
    one-hot or thermometer columns of bounded counters (`counter_scale` then unused).
    `dict_obs` returns {"ground", "state", "counters"} instead of one flat float32 vector.
    `configurations` chooses the set counterfactual experience ranges over: "seen" (the thesis
    footnote: configurations met so far, the default), "reachable" (all within the horizon) or
    any `ConfigurationSet`.
    """

    def __init__(self, env: gym.Env, machine: Machine | str | Path, *,
                 counter_scale: float | None = None, dict_obs: bool = False,
                 counter_code: Any = None,
                 configurations: str | ConfigurationSet = "seen",
                 horizon: int | None = None) -> None:
        machine = as_machine(machine)
        gym.utils.RecordConstructorArgs.__init__(  # lets env_checker and env.spec rebuild it
            self, machine=machine, counter_scale=counter_scale, dict_obs=dict_obs,
            counter_code=counter_code,
            configurations=configurations if isinstance(configurations, str) else "seen",
            horizon=horizon)
        super().__init__(env)
        check_compatible(env, machine)
        if counter_scale is not None and not counter_scale > 0:
            raise ValueError(f"counter_scale must be positive, got {counter_scale}")
        self.machine = machine
        self.counter_scale = counter_scale
        self.counter_code = counter_code
        self.dict_obs = dict_obs
        self.configs = (configuration_set(machine, configurations, horizon)
                        if isinstance(configurations, str) else configurations)
        self.labels = LabelReader(machine)
        self._terminal = machine.terminal.tolist()
        # reward terms read features: only then are they passed to the machine (and copied)
        self.features_needed = bool(reward_features(machine))
        self._part_cache: dict[int, tuple] = {}

        ground_space = env.observation_space
        if isinstance(ground_space, spaces.Discrete):
            self._g_dim, self._g_discrete = int(ground_space.n), True
            self._g_start = int(ground_space.start)
            g_low, g_high = np.zeros(self._g_dim), np.ones(self._g_dim)
        elif isinstance(ground_space, spaces.Box):
            self._g_dim, self._g_discrete = int(np.prod(ground_space.shape)), False
            self._g_start = 0
            g_low, g_high = ground_space.low.ravel(), ground_space.high.ravel()
        else:
            raise ProductError(f"ground observation space {ground_space} is not supported "
                               f"(Discrete or Box only)")
        n_u, k = machine.num_states, machine.num_counters
        self._u_off = self._g_dim
        self._c_off = self._g_dim + n_u
        width = k if counter_code is None else counter_code.width
        self.obs_dim = self._c_off + width
        if counter_code is None:
            bound = self._counter_bound(env, horizon)
            c_low, c_high = np.full(k, -bound), np.full(k, bound)
        else:  # one-hot / thermometer columns are 0 or 1
            k, c_low, c_high = width, np.zeros(width), np.ones(width)
        c_space = spaces.Box(c_low.astype(np.float32), c_high.astype(np.float32), shape=(k,),
                             dtype=np.float32)
        if dict_obs:
            self.observation_space = spaces.Dict({
                "ground": ground_space,
                "state": spaces.Discrete(n_u),
                "counters": c_space,
            })
        else:
            low = np.concatenate([g_low, np.zeros(n_u), c_low])
            high = np.concatenate([g_high, np.ones(n_u), c_high])
            self.observation_space = spaces.Box(low.astype(np.float32),
                                                high.astype(np.float32), dtype=np.float32)
        self.action_space = env.action_space
        self.state, self.counters = machine.initial()
        self._ground_obs: Any = None

    def _counter_bound(self, env: gym.Env, horizon: int | None) -> float:
        """Γ (scaled) over the longest episode any party allows; infinite when none says."""
        from cra_lang.machine.configurations import gamma_bound

        lengths = [h for h in (horizon, self.machine.horizon,
                               getattr(env.unwrapped, "max_steps", None)) if h]
        if not lengths or not self.machine.num_counters:
            return np.inf
        gamma = float(gamma_bound(self.machine, int(max(lengths))))
        return gamma / self.counter_scale if self.counter_scale else gamma

    # ------------------------------------------------------------------ labels and encoding
    def label_of(self, labels: frozenset[str]) -> int:
        """Label index of the env's proposition set; propositions the spec ignores are dropped."""
        try:
            return self.labels(labels)
        except ValueError as e:
            raise ProductError(str(e)) from None

    def step_label(self, info: Mapping[str, Any]) -> int:
        """The label index of a step's info (the product's own, else read from its labels)."""
        label = info.get("label")
        return self.label_of(info["labels"]) if label is None else label

    def step_features(self, info: Mapping[str, Any]) -> Any:
        """A step's features when the machine's reward terms read them, else None."""
        return info.get("features") if self.features_needed else None

    def _scaled(self, counters) -> np.ndarray:
        if self.counter_code is not None:
            return self.counter_code.encode(np.asarray(counters, dtype=np.int64))
        c = np.asarray(counters, dtype=np.float32)
        return c / np.float32(self.counter_scale) if self.counter_scale else c

    def _observe(self, ground_obs: Any) -> Any:
        if self.dict_obs:
            return {"ground": ground_obs, "state": int(self.state),
                    "counters": self._scaled(self.counters)}
        out = np.zeros(self.obs_dim, dtype=np.float32)
        if self._g_discrete:
            out[int(ground_obs) - self._g_start] = 1.0
        else:
            out[:self._g_dim] = np.asarray(ground_obs, dtype=np.float32).ravel()
        out[self._u_off + self.state] = 1.0
        if self.counters and self.counter_code is not None:
            out[self._c_off:] = self._scaled(self.counters)
        elif self.counters:
            out[self._c_off:] = self.counters
            if self.counter_scale:
                out[self._c_off:] /= self.counter_scale
        return out

    def machine_part(self, states: np.ndarray, counters: np.ndarray) -> np.ndarray:
        """The machine columns of flat observations: one-hot state, then (scaled) counters."""
        states = np.asarray(states, dtype=np.int64)
        n = states.shape[0]
        out = np.zeros((n, self.obs_dim - self._g_dim), dtype=np.float32)
        out[np.arange(n), states] = 1.0
        if self.machine.num_counters:
            out[:, self._c_off - self._g_dim:] = self._scaled(
                np.asarray(counters).reshape(n, self.machine.num_counters))
        return out

    def _with_ground(self, ground_obs: Any, part: np.ndarray) -> np.ndarray:
        """Flat observations: ground columns from `ground_obs` (one, or one per row) + `part`."""
        return self._fill_ground(self._template(part), ground_obs)

    def _template(self, part: np.ndarray) -> np.ndarray:
        """Flat observations with zero ground columns and the given machine columns."""
        out = np.zeros((part.shape[0], self.obs_dim), dtype=np.float32)
        out[:, self._g_dim:] = part
        return out

    def _fill_ground(self, out: np.ndarray, ground_obs: Any) -> np.ndarray:
        """Write the ground columns into `out`, whose ground columns are zero."""
        if self._g_discrete:
            if isinstance(ground_obs, int | np.integer):
                out[:, int(ground_obs) - self._g_start] = 1.0
                return out
            g = np.asarray(ground_obs, dtype=np.int64) - self._g_start
            if g.ndim == 0:
                out[:, int(g)] = 1.0
            else:
                out[np.arange(out.shape[0]), g] = 1.0
        else:
            g = np.asarray(ground_obs, dtype=np.float32)
            n = out.shape[0]
            out[:, :self._g_dim] = g.reshape(n if g.size == n * self._g_dim else 1, -1)
        return out

    def encode(self, ground_obs: Any, states: np.ndarray, counters: np.ndarray) -> Any:
        """Product observations for N configurations over one ground observation (or N of them).

        Returns float32 [N, D] (or a dict of batched arrays with `dict_obs`).
        """
        states = np.asarray(states, dtype=np.int64)
        n = states.shape[0]
        counters = np.asarray(counters).reshape(n, self.machine.num_counters)
        if self.dict_obs:
            g = np.asarray(ground_obs)
            ground_shape = self.env.observation_space.shape or ()
            if g.shape == tuple(ground_shape):
                g = np.broadcast_to(g, (n, *g.shape)).copy()
            return {"ground": g, "state": states.copy(), "counters": self._scaled(counters)}
        return self._with_ground(ground_obs, self.machine_part(states, counters))

    def ground_part(self, obs: Any) -> Any:
        """The ground observation inside a product observation (inverse of the encoding)."""
        if self.dict_obs:
            return obs["ground"]
        g = np.asarray(obs)[..., :self._g_dim]
        if self._g_discrete:
            if g.ndim == 1:
                return int(g.argmax()) + self._g_start
            return g.argmax(axis=-1) + self._g_start
        return g.reshape(*g.shape[:-1], *self.env.observation_space.shape)

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[Any, dict[str, Any]]:
        obs, info = self.env.reset(seed=seed, options=options)
        self.state, self.counters = self.machine.initial()
        self._ground_obs = obs
        info = dict(info)
        info.update(machine_state=self.state, counters=self.counters,
                    labels=info.get("labels", frozenset()), label=0)
        return self._observe(obs), info

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        obs, ground_reward, ground_term, truncated, info = self.env.step(action)
        labels = info["labels"]
        label = self.label_of(labels)
        feats = self.step_features(info)
        u, c, r = self.machine.step(self.state, self.counters, label, feats)
        self.state, self.counters = u, c
        self._ground_obs = obs
        info["machine_state"] = u
        info["counters"] = c
        info["label"] = label
        info["ground_reward"] = ground_reward
        info["ground_terminated"] = ground_term
        terminated = self._terminal[u] or bool(ground_term)
        return self._observe(obs), float(r), terminated, bool(truncated), info

    # ------------------------------------------------------------------ counterfactuals
    def counterfactual_experience(self, obs: Any, action: Any, next_obs: Any,
                                  info: Mapping[str, Any]
                                  ) -> tuple[Any, np.ndarray, np.ndarray, Any, np.ndarray]:
        """Every counterfactual transition of one real step, as replay-buffer arrays.

        `obs`/`next_obs` are the product observations of the step (only their ground part is
        used) and `info` the step's info.  Returns (obs [N, D], action [N], reward [N],
        next_obs [N, D], terminal [N]) over the non-terminal configurations of `configs`;
        terminal is machine-terminal or ground-terminated.
        """
        label, feats = self.step_label(info), self.step_features(info)
        if "machine_state" in info:  # the real successor joins a growing set (no-op if fixed)
            self.configs.observe(info["machine_state"], info["counters"])
        out = counterfactual_outcomes(self.machine, self.configs, label, feats)
        g, g_next = self.ground_part(obs), self.ground_part(next_obs)
        if self.dict_obs:
            o = self.encode(g, out.states, out.counters)
            o_next = self.encode(g_next, out.next_states, out.next_counters)
        else:
            src, dst = self._templates(out)
            o, o_next = self._fill_ground(src.copy(), g), self._fill_ground(dst.copy(), g_next)
        n = len(out)
        if isinstance(action, int | np.integer):
            actions = np.full(n, action)
        else:
            actions = np.repeat(np.asarray(action)[None], n, axis=0)
        ground_end = bool(info.get("ground_terminated"))
        terminal = np.ones(n, dtype=bool) if ground_end else out.terminal.copy()
        return o, actions, out.rewards.copy(), o_next, terminal

    def _templates(self, out) -> tuple[np.ndarray, np.ndarray]:
        """Flat observations of an Outcomes' sources and successors with zero ground columns;
        kept while `counterfactual_outcomes` keeps reusing the same (cached) Outcomes."""
        hit = self._part_cache.get(id(out))
        if hit is not None and hit[0] is out:
            return hit[1], hit[2]
        parts = (self._template(self.machine_part(out.states, out.counters)),
                 self._template(self.machine_part(out.next_states, out.next_counters)))
        if not out.rewards.flags.writeable:  # cached by counterfactual_outcomes: reused
            if len(self._part_cache) > 4 * self.machine.num_labels:
                self._part_cache.clear()
            self._part_cache[id(out)] = (out, *parts)
        return parts


__all__ = ["CRAEnv", "ProductError", "as_machine", "check_compatible", "reward_features"]
