"""PPO on the product MDP (Stable-Baselines3, no counterfactuals): an outside reference.

Issue 29 asks for the algorithm most users would try first next to the thesis's learners: SB3's
own PPO on the same product env (ground observation, one-hot machine state, counters as
`counter_encoding` says), rewarded and ended by the machine, with the preset's learning rate,
minibatch (`batch_size`), γ, `net_arch` (one MLP each for policy and value) and the PPO fields
(`ppo_rollout` = SB3's n_steps, `ppo_epochs`, `gae_lambda`, `clip_range`, `ent_coef`).  Being
on-policy it has no replay buffer, so no counterfactual experience, no ε and no target
network.  It acts in Discrete or Box action spaces; greedy evaluation is `deterministic=True`
(the categorical's mode, the Gaussian's mean).  The SB3 path only: the deep lockstep trainer
has no on-policy learner.
"""

from __future__ import annotations

from typing import Any

from cra_lang.machine.machine import Machine
from cra_lang.rl.deep.env import Products, vec_env
from cra_lang.rl.presets import DeepHyper
from cra_lang.rl.product import CRAEnv
from cra_lang.rl.registry import DeepAlgo


def build_ppo(algo: DeepAlgo, machine: Machine, env_id: str, preset: DeepHyper, seed: int,
              total_steps: int, n_envs: int = 1, env_kwargs: dict[str, Any] | None = None
              ) -> tuple[Any, CRAEnv]:
    """(SB3 PPO, a product env of the run's settings) for `algo` (learner "ppo")."""
    from stable_baselines3 import PPO

    del total_steps  # SB3's learn rounds the budget up to whole rollouts itself
    products = Products.of(env_id, machine, env_kwargs, preset.obs_normalize,
                           preset.counter_encoding)
    venv = vec_env([lambda i=i: products.make(seed + 1000 * i) for i in range(n_envs)])
    venv.seed(seed)
    model = PPO("MlpPolicy", venv, seed=seed, device="cpu", **preset.ppo_kwargs())
    return model, products.make()


__all__ = ["build_ppo"]
