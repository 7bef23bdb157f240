"""Ground-observation scaling for the deep algorithms (`DeepHyper.obs_normalize`).

PuckWorld-v0's observation puts velocities in ±0.05 next to positions in [0, 1], so an MLP
barely sees the velocity its control depends on.  With `obs_normalize="box"` every ground
observation dimension whose Box bounds [low, high] are finite (and high > low) is mapped
affinely to [-1, 1]:

    x' = (x - low) / (high - low) * 2 - 1       (float32, as the product encoding stores it)

Dimensions with an infinite bound, with high <= low, or whose width high - low overflows
float32 (bounds of ±3.4e38 standing for "unbounded") are left as they are; a Discrete
ground space (one-hot in the product observation, already in [0, 1]) is not scaled at all.
Values outside the bounds are mapped by the same formula, not clipped.  The machine part of
the product observation (one-hot state, counters / scale) is unchanged.

One mapping (`BoxScaling`), applied where ground observations enter each trainer, so the
network of either trainer sees the same inputs for the same ground observations:

* the SB3 path (`env.make_product`): `ScaledGround`, a gymnasium observation wrapper between
  the ground env and `CRAEnv`; the product env, the counterfactual buffer's rows and the greedy
  evaluation all read the scaled observation;
* the lockstep trainer (`lockstep_agent.DeepLockstep`): `ScaledBatch` around the K-lane
  batched env (training and evaluation envs), so acting, the replay's stored grounds, the
  option layer's SMDP transitions and greedy evaluation read it — each observation is scaled
  once, when the env returns it (one (K, G) numpy expression per env step).

Labels and reward features come from the env's own state (`info["labels"]`,
`info["features"]`; `VectorPuckWorld.step`'s bitmasks and `features()`), never from the
observation, so neither changes; nor does the scripted PuckWorld controller, which runs on
its own unwrapped env.  `"off"` builds no wrapper: the code path is the one without the option.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

MODES = ("off", "box")


@dataclass(frozen=True, eq=False)
class BoxScaling:
    """x -> (x - low) / span * 2 - 1 on the scaled dimensions, x elsewhere (float32)."""

    low: np.ndarray  # (S,) float32 lower bounds of the scaled dimensions
    span: np.ndarray  # (S,) float32 high - low of the scaled dimensions
    part: np.ndarray | None  # (S,) the scaled dimensions' indices; None when all G are

    @classmethod
    def of(cls, space: spaces.Box) -> BoxScaling:
        """The scaling of a Box space's bounds (flattened, as `CRAEnv` flattens the ground)."""
        low = np.asarray(space.low, dtype=np.float64).ravel()
        high = np.asarray(space.high, dtype=np.float64).ravel()
        # a float32-overflowing width (±3.4e38 standing for "unbounded") counts as infinite
        with np.errstate(over="ignore", invalid="ignore"):
            width = (high - low).astype(np.float32)
        scaled = np.isfinite(low) & np.isfinite(high) & (high > low) & np.isfinite(width)
        part = np.flatnonzero(scaled)
        return cls(low[part].astype(np.float32), width[part],
                   None if part.size == low.size else part)

    def __call__(self, x: Any) -> np.ndarray:
        """Scaled float32 observations (..., G): the last axis is the flat ground."""
        x = np.asarray(x, dtype=np.float32)
        if self.part is None:  # in place after the first op: ~2 us less per call
            y = np.subtract(x, self.low)
            y /= self.span
            y *= 2
            y -= 1
            return y
        y = x.copy()
        y[..., self.part] = (x[..., self.part] - self.low) / self.span * 2 - 1
        return y

    def space(self, space: spaces.Box) -> spaces.Box:
        """The Box the scaled observations lie in: [-1, 1] where scaled, the old bounds else."""
        low = self(np.ravel(space.low)).reshape(space.shape)
        high = self(np.ravel(space.high)).reshape(space.shape)
        return spaces.Box(low, high, dtype=np.float32)


def scaling(mode: str, space: spaces.Space) -> BoxScaling | None:
    """The scaling `mode` asks for on a ground space; None when nothing is to be scaled."""
    if mode not in MODES:
        raise ValueError(f"obs_normalize={mode!r}: must be one of {', '.join(MODES)}")
    if mode == "off" or not isinstance(space, spaces.Box):
        return None
    return BoxScaling.of(space)


class ScaledGround(gym.ObservationWrapper):
    """The SB3 path: a ground env whose observations (and Box) are scaled by `BoxScaling`."""

    def __init__(self, env: gym.Env, scale: BoxScaling):
        super().__init__(env)
        self.scale = scale
        self.observation_space = scale.space(env.observation_space)

    def observation(self, observation: Any) -> np.ndarray:
        return self.scale(np.ravel(observation)).reshape(self.observation_space.shape)


def scaled_ground(env: gym.Env, mode: str) -> gym.Env:
    """`env` itself when `mode` scales nothing, else wrapped in `ScaledGround`."""
    s = scaling(mode, env.observation_space)
    return env if s is None else ScaledGround(env, s)


class ScaledBatch:
    """The lockstep trainer: a batched env whose `reset`/`step`/`observation` are scaled.

    Everything else (`propositions`, `obs_dim`, `n_actions`, `features()`, `set_state`, ...)
    is the wrapped env's.
    """

    def __init__(self, env: Any, scale: BoxScaling):
        self.env, self.scale = env, scale

    def __getattr__(self, name: str) -> Any:
        if name in ("env", "scale"):  # not set yet (copy, unpickling): no recursion
            raise AttributeError(name)
        return getattr(self.env, name)

    def reset(self, *args: Any, **kwargs: Any) -> np.ndarray:
        return self.scale(self.env.reset(*args, **kwargs))

    def step(self, actions: np.ndarray) -> tuple[Any, ...]:
        obs, *rest = self.env.step(actions)
        return (self.scale(obs), *rest)

    def observation(self) -> np.ndarray:
        return self.scale(self.env.observation())


def ground_space(env_id: str, env_kwargs: dict[str, Any] | None = None) -> spaces.Space:
    """The observation space of the registered ground env (what `make_product` builds)."""
    import cra_lang.envs  # noqa: F401 - registers the environments

    env = gym.make(env_id, **(env_kwargs or {}))
    try:
        return env.observation_space
    finally:
        env.close()


def scaled_batches(env: Any, factory: Callable[[int], Any], mode: str, env_id: str,
                   env_kwargs: dict[str, Any] | None) -> tuple[Any, Callable[[int], Any]]:
    """(env, factory) of a lockstep agent, both scaled when `mode` asks for it.

    "off" returns them unchanged (no ground env is built).  The bounds are the registered
    ground env's, as on the SB3 path.
    """
    if mode == "off":
        return env, factory
    s = scaling(mode, ground_space(env_id, env_kwargs))
    if s is None:
        return env, factory
    return ScaledBatch(env, s), lambda n: ScaledBatch(factory(n), s)


__all__ = ["MODES", "BoxScaling", "ScaledBatch", "ScaledGround", "ground_space",
           "scaled_batches", "scaled_ground", "scaling"]
