"""The continuous-action deep algorithms: SB3's SAC or TD3 + the counterfactual buffer.

The same buffer and generators as the DQN family (`generators`): "none" stores the real
transition, "states" every machine state's (CRM), "configs" every reachable configuration's
(Algorithm 4's rows).  Unlike CDQN the batch is not multiplied by |U| and there is no β: the
reward_machines project's CRM for DDPG/TD3 adds the counterfactual rows to the buffer and
trains as usual, which is what this does.  TD3 explores with Gaussian action noise (σ = 0.1 of
the half-range, rl-zoo's setting); SAC by its entropy term.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cra_lang.machine.machine import Machine
from cra_lang.rl.deep.buffer import CounterfactualReplayBuffer
from cra_lang.rl.deep.env import Products, vec_env
from cra_lang.rl.deep.generators import make_generator, rows_per_step
from cra_lang.rl.presets import DeepHyper
from cra_lang.rl.product import CRAEnv
from cra_lang.rl.registry import DeepAlgo

TD3_NOISE = 0.1
"""TD3's exploration noise, as a fraction of each action dimension's half-range."""


class ActionSpaceError(ValueError):
    """The environment's actions do not suit the learner (Box for SAC/TD3)."""


def learner_class(algo: DeepAlgo) -> Any:
    """SB3's class for the algorithm's learner (imports SB3)."""
    from stable_baselines3 import SAC, TD3

    return {"sac": SAC, "td3": TD3}[algo.learner]


def continuous_kwargs(algo: DeepAlgo, preset: DeepHyper, env: CRAEnv, total_steps: int,
                      rows: int) -> dict[str, Any]:
    """SB3 SAC/TD3 arguments: the preset's core, TD3's noise, a buffer no larger than fills."""
    from gymnasium import spaces

    space = env.action_space
    if not isinstance(space, spaces.Box):
        raise ActionSpaceError(f"{algo.name} needs a continuous (Box) action space; the "
                               f"environment's is {space}: use a DQN-family algorithm")
    kw = preset.continuous_kwargs()
    if algo.learner == "td3":
        from stable_baselines3.common.noise import NormalActionNoise

        half = (np.asarray(space.high, dtype=np.float64) - space.low) / 2.0
        kw["action_noise"] = NormalActionNoise(np.zeros(space.shape), TD3_NOISE * half)
    # memory only: a ring that never wraps within the run behaves identically
    kw["buffer_size"] = int(min(kw["buffer_size"], total_steps * rows + 1))
    return kw


def build_continuous(algo: DeepAlgo, machine: Machine, env_id: str, preset: DeepHyper,
                     seed: int, total_steps: int, n_envs: int = 1,
                     env_kwargs: dict[str, Any] | None = None) -> tuple[Any, CRAEnv]:
    """(SB3 SAC or TD3, generator env) for a continuous-action algorithm."""
    products = Products.of(env_id, machine, env_kwargs, preset.obs_normalize,
                           preset.counter_encoding)
    gen_env = products.make()
    kw = continuous_kwargs(algo, preset, gen_env, total_steps, rows_per_step(algo, gen_env))
    venv = vec_env([lambda i=i: products.make(seed + 1000 * i) for i in range(n_envs)])
    venv.seed(seed)
    model = learner_class(algo)("MlpPolicy", venv, seed=seed, device="cpu",
                                replay_buffer_class=CounterfactualReplayBuffer,
                                replay_buffer_kwargs={
                                    "generator": make_generator(algo, gen_env, preset)},
                                **kw)
    return model, gen_env


__all__ = ["TD3_NOISE", "ActionSpaceError", "build_continuous", "continuous_kwargs",
           "learner_class"]
