"""Box-observation lanes for the deep lockstep trainer: batched PuckWorld, or any labelled env.

The deep lockstep trainer (`cra_lang.rl.deep.lockstep`) steps one environment per seed every
env step.  It reads the lanes through the interface `VectorPuckWorld` defines (see
`cra_lang.envs.vector_puck`): ``reset(seeds, mask)`` -> float32 observations (K, G);
``step(actions)`` -> (obs, label bitmasks over `propositions`, terminated, truncated);
``features()`` -> the reward features of s' per lane; attributes `propositions`,
`exclusive`, `obs_dim`, `n_actions`, `num_envs`.

`box_lanes` is the one place that decides which class provides them: PuckWorld-v0 has a
batched implementation; any other registered environment whose unwrapped env is a
`LabelledEnv` (a shipped one, or a user's env labelled through `LabelledGym-v0`, which is how
``cra train --labels`` builds it) with Discrete actions and a Box observation runs in
`GenericBoxVectorEnv`: one ordinary ``gym.make`` instance per lane — the same wrapped env the
SB3 path builds (`rl.deep.env.make_product`), so it steps exactly as a single env does.  Its
actions are Discrete (the DQN family) or a Box (SAC: then `n_actions` is 0 and `action_low`,
`action_high` give the bounds of the (K, A) float actions `step` takes).

Unlike PuckWorld such an env may terminate (MiniGrid does on the goal) and truncates by its
own limit.  As in `GenericVectorEnv` there is no autoreset: the caller resets the lanes whose
episode ended.  A lane whose episode ended and that is stepped again before its reset (greedy
evaluation steps every lane until the last one finishes) stays where it is: it returns its
final observation, no labels and neither flag, and its env is not stepped (some envs refuse a
step after the end).

Torch-free: the experiments layer asks `supports_box_lanes` without importing torch.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

from cra_lang.envs.base import LabelledEnv
from cra_lang.envs.vector import Seeds, label_mask
from cra_lang.envs.vector_puck import VectorPuckWorld


class BoxLanes(Protocol):
    """What the deep lockstep trainer calls on its K environments (see the module doc)."""

    propositions: tuple[str, ...]
    exclusive: bool
    obs_dim: int
    n_actions: int  # Discrete actions; 0 for a Box action space
    num_envs: int

    def reset(self, seeds: Seeds = None, mask: np.ndarray | None = None) -> np.ndarray: ...

    def step(self, actions: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]: ...

    def features(self) -> dict[str, np.ndarray]: ...


BATCHED_BOX: dict[str, Callable[..., BoxLanes]] = {"PuckWorld-v0": VectorPuckWorld}
"""Environments with a batched implementation: (num_envs, **env_kwargs) -> lanes."""


class GenericBoxVectorEnv:
    """K ordinary instances of a Box-observation `LabelledEnv`, one per lane, with Discrete or
    Box actions.

    `make` builds one wrapped instance (``gym.make(env_id, **kwargs)``); lane i reset with seed
    s is that env's ``reset(seed=s)`` and continues its own stream on unseeded resets.
    """

    def __init__(self, make: Callable[[], Any], num_envs: int):
        if num_envs < 1:
            raise ValueError("num_envs must be at least 1")
        first = make()
        ground = first.unwrapped
        if not isinstance(ground, LabelledEnv):
            raise ValueError(f"{type(ground).__name__} is not a LabelledEnv (it reports no "
                             f"labels)")
        kind = _action_kind(first)
        if kind is None:
            raise ValueError("the deep lockstep trainer needs a Box observation and Discrete "
                             f"or Box actions (got {first.observation_space}, "
                             f"{first.action_space})")
        k = self.num_envs = int(num_envs)
        self.envs = [first] + [make() for _ in range(k - 1)]
        self.propositions = tuple(ground.propositions)
        self.exclusive = bool(ground.exclusive)
        self.feature_names = tuple(ground.features or ())
        self.obs_dim = int(np.prod(first.observation_space.shape))
        space = first.action_space
        self.continuous = kind == "box"
        self.n_actions = 0 if self.continuous else int(space.n)
        self.action_dim = int(np.prod(space.shape)) if self.continuous else 0
        if self.continuous:
            self.action_low = np.asarray(space.low, dtype=np.float32).reshape(-1)
            self.action_high = np.asarray(space.high, dtype=np.float32).reshape(-1)
        self.obs = np.zeros((k, self.obs_dim), dtype=np.float32)
        self.over = np.zeros(k, dtype=bool)  # the lane's episode ended; not stepped until reset
        self._feats: list[dict[str, Any]] = [{} for _ in range(k)]

    def reset(self, seeds: Seeds = None, mask: np.ndarray | None = None) -> np.ndarray:
        """Reset the lanes in `mask` (all when None); seeded lanes start a new stream."""
        lanes = np.arange(self.num_envs) if mask is None else np.flatnonzero(mask)
        if seeds is not None and len(seeds) != self.num_envs:
            raise ValueError(f"need one seed per lane ({self.num_envs}), got {len(seeds)}")
        for i in lanes.tolist():
            seed = None if seeds is None or seeds[i] is None else int(seeds[i])
            obs, info = self.envs[i].reset(seed=seed)
            self._record(i, obs, info)
        self.over[lanes] = False
        return self.obs.copy()

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Step every lane whose episode goes on: (obs (K, G), label bitmasks, term, trunc)."""
        a = self._actions(actions)
        labels = np.zeros(self.num_envs, dtype=np.int64)
        term = np.zeros(self.num_envs, dtype=bool)
        trunc = np.zeros(self.num_envs, dtype=bool)
        for i in np.flatnonzero(~self.over).tolist():
            obs, _, te, tr, info = self.envs[i].step(a[i] if self.continuous else int(a[i]))
            self._record(i, obs, info)
            labels[i] = label_mask(info["labels"], self.propositions)
            term[i], trunc[i] = bool(te), bool(tr)
        self.over |= term | trunc
        return self.obs.copy(), labels, term, trunc

    def _actions(self, actions: np.ndarray) -> np.ndarray:
        """The lanes' actions checked: (K,) ints in range, or (K, A) floats within the box."""
        if self.continuous:
            a = np.asarray(actions, dtype=np.float32)
            if a.shape != (self.num_envs, self.action_dim):
                raise ValueError(f"need ({self.num_envs}, {self.action_dim}) actions")
            return np.clip(a, self.action_low, self.action_high)
        a = np.asarray(actions, dtype=np.int64)
        if a.shape != (self.num_envs,) or ((a < 0) | (a >= self.n_actions)).any():
            raise ValueError(f"need {self.num_envs} actions in [0, {self.n_actions})")
        return a

    def _record(self, i: int, obs: Any, info: dict[str, Any]) -> None:
        """Lane i's observation (flattened, as CRAEnv's ground columns) and features."""
        self.obs[i] = np.asarray(obs, dtype=np.float32).ravel()
        if self.feature_names:
            self._feats[i] = info["features"]

    def features(self) -> dict[str, np.ndarray]:
        """The reward features of each lane's current state: float64 (K, dim) or (K,)."""
        return {name: np.stack([np.asarray(f[name], dtype=np.float64) for f in self._feats])
                for name in self.feature_names}

    def close(self) -> None:
        for env in self.envs:
            env.close()


def _is_box(space: Any) -> bool:
    return isinstance(space, gym.spaces.Box)


def _is_discrete(space: Any) -> bool:
    return isinstance(space, gym.spaces.Discrete)


def _maker(env_id: str, env_kwargs: dict[str, Any] | None) -> Callable[[], Any]:
    import cra_lang.envs  # noqa: F401  (registers the ids)

    kwargs = dict(env_kwargs or {})
    return lambda: gym.make(env_id, **kwargs)


def box_lanes(env_id: str, env_kwargs: dict[str, Any] | None, num_envs: int) -> BoxLanes:
    """`num_envs` lanes of `env_id`: the batched class when there is one, else generic."""
    batched = BATCHED_BOX.get(env_id)
    if batched is not None:
        return batched(num_envs, **dict(env_kwargs or {}))
    return GenericBoxVectorEnv(_maker(env_id, env_kwargs), num_envs)


def supports_box_lanes(env_id: str, env_kwargs: dict[str, Any] | None = None,
                       actions: str = "discrete") -> bool:
    """Whether `box_lanes` can build `env_id` with `actions` ("discrete" or "box") actions (a
    batched id, or a probe env that fits)."""
    if env_id in BATCHED_BOX:
        return actions == "discrete"
    return _probed(env_id, env_kwargs)[1] == actions


def ground_dim(env_id: str, env_kwargs: dict[str, Any] | None = None) -> int | None:
    """The lanes' observation width G, or None when `box_lanes` cannot build `env_id`.

    Probes are remembered per (id, repr of the kwargs): the experiments ask once per algorithm.
    """
    batched = BATCHED_BOX.get(env_id)
    if batched is not None:  # its width may depend on the arguments (one lane is cheap)
        return int(batched(1, **dict(env_kwargs or {})).obs_dim)  # type: ignore[attr-defined]
    return _probed(env_id, env_kwargs)[0]


_PROBED: dict[tuple[str, str], tuple[int | None, str | None]] = {}


def _probed(env_id: str, env_kwargs: dict[str, Any] | None) -> tuple[int | None, str | None]:
    """`_probe`'s answer, remembered per (id, repr of the kwargs)."""
    key = (env_id, repr(sorted(dict(env_kwargs or {}).items())))
    if key not in _PROBED:
        _PROBED[key] = _probe(env_id, env_kwargs)
    return _PROBED[key]


def _probe(env_id: str, env_kwargs: dict[str, Any] | None) -> tuple[int | None, str | None]:
    """(G, action kind) of one env of `env_id` if it is a LabelledEnv with Box observations
    and Discrete or Box actions; else (None, None)."""
    try:
        env = _maker(env_id, env_kwargs)()
    except Exception:  # an env that cannot be made is validate's to report, not ours
        return None, None
    try:
        kind = _action_kind(env)
        if kind is None or not isinstance(env.unwrapped, LabelledEnv):
            return None, None
        return int(np.prod(env.observation_space.shape)), kind
    finally:
        env.close()


def _action_kind(env: Any) -> str | None:
    """"discrete" or "box" for a Box-observation env with such actions, else None."""
    if not _is_box(env.observation_space):
        return None
    if _is_discrete(env.action_space):
        return "discrete"
    return "box" if _is_box(env.action_space) else None


__all__ = ["BATCHED_BOX", "BoxLanes", "GenericBoxVectorEnv", "box_lanes", "ground_dim",
           "supports_box_lanes"]
