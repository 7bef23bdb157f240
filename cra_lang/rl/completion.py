"""How likely a uniformly random agent is to complete a task (Bester 2024, Figure 4.9).

Sparse-reward learners without counterfactual experience only learn from completed episodes,
so this probability predicts how hard a task is for them (Section 4.6.2).  It is estimated by
Monte Carlo over episodes of the product MDP (`CRAEnv`), with a Wilson 95% interval, which stays
inside [0, 1] and is honest when no or every episode succeeds.
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np

Z95 = 1.959963984540054


class Completion(NamedTuple):
    """Estimated completion probability and its 95% interval; unpacks as (p, low, high)."""

    p: float
    ci_low: float
    ci_high: float


def wilson_interval(successes: int, trials: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion."""
    if trials <= 0:
        raise ValueError("need at least one trial")
    p = successes / trials
    denom = 1.0 + z * z / trials
    centre = (p + z * z / (2 * trials)) / denom
    half = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / denom
    low = 0.0 if successes == 0 else max(0.0, centre - half)
    high = 1.0 if successes == trials else min(1.0, centre + half)
    return low, high


def _make_env(env_id_or_env: Any, env_kwargs: dict[str, Any] | None):
    if isinstance(env_id_or_env, str):
        import gymnasium as gym

        import cra_lang.envs  # noqa: F401 - registers the environments

        try:
            return gym.make(env_id_or_env, **(env_kwargs or {})).unwrapped
        except gym.error.Error as e:
            raise ValueError(f"cannot make environment {env_id_or_env!r}: {e}") from None
    if env_kwargs:
        raise ValueError("env_kwargs only apply when the environment is given by its id")
    return env_id_or_env


def completion_probability(spec_or_machine: Any, env_id_or_env: Any, *, episodes: int = 10_000,
                           horizon: int | None = None, seed: int = 0,
                           reset_options: dict[str, Any] | None = None,
                           env_kwargs: dict[str, Any] | None = None) -> Completion:
    """Probability that uniformly random actions succeed within `horizon`: reach an accepting
    state, or for a continuing task reach its success return (`Machine.succeeded`).

    `horizon` defaults to the spec's; episodes also end when the environment truncates them.
    `reset_options` fix task parameters per episode (e.g. {"n": 3} in LetterWorld, the task
    complexity of Figure 4.9).  Episode i resets with seed `seed + i`, so results reproduce.
    """
    from cra_lang.rl.product import CRAEnv, as_machine

    if episodes <= 0:
        raise ValueError("episodes must be positive")
    machine = as_machine(spec_or_machine)
    horizon = horizon if horizon is not None else machine.horizon
    if horizon is None or horizon <= 0:
        raise ValueError(f"spec {machine.name!r} declares no horizon; pass a positive one")
    env = CRAEnv(_make_env(env_id_or_env, env_kwargs), machine)
    n_actions = getattr(env.action_space, "n", None)
    if n_actions is None:
        raise ValueError(f"a uniformly random agent needs a Discrete action space, not "
                         f"{env.action_space}")
    rng = np.random.default_rng(seed)
    successes = 0
    for i in range(episodes):
        env.reset(seed=seed + i, options=reset_options)
        actions = rng.integers(n_actions, size=horizon).tolist()
        ret = 0.0
        for a in actions:
            _, r, term, trunc, _ = env.step(a)
            ret += r
            if term or trunc:
                break
        successes += bool(machine.succeeded(env.state, ret))
    low, high = wilson_interval(successes, episodes)
    return Completion(successes / episodes, low, high)


__all__ = ["Completion", "completion_probability", "wilson_interval"]
