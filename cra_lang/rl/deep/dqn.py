"""The non-hierarchical deep algorithms: one SB3 DQN + the counterfactual buffer.

`build_dqn` makes the model of a `registry.DeepAlgo` without options: its buffer's generator
(`generators`), batch and buffer scaled by |U|, and β gradient steps (`dqn_kwargs`, shared
with the hierarchical builder).  With action repeat or n-step returns (`segments`) the
training envs hold each action for k steps (`ActionRepeat`), the buffer's generator is a
`SpanGenerator`, and SB3 counts decisions: learning_starts and target_update_interval become
⌈T / k⌉ of them (`Decisions`), train_freq is SB3's own (decisions).
"""

from __future__ import annotations

from typing import Any

from cra_lang.machine.machine import Machine
from cra_lang.rl.deep.buffer import CounterfactualReplayBuffer
from cra_lang.rl.deep.env import Products, vec_env
from cra_lang.rl.deep.generators import make_generator, rows_per_step
from cra_lang.rl.deep.segments import ActionRepeat, Decisions, SpanGenerator, lever_refusal
from cra_lang.rl.presets import DeepHyper
from cra_lang.rl.product import CRAEnv
from cra_lang.rl.registry import DeepAlgo


def num_live_states(machine: Machine) -> int:
    return max(1, int((~machine.terminal).sum()))


def dqn_kwargs(algo: DeepAlgo, preset: DeepHyper, machine: Machine, total_steps: int,
               rows: int) -> dict[str, Any]:
    """SB3 DQN arguments for `algo`: |U| scaling, β, and a buffer no larger than can fill."""
    kw = preset.sb3_kwargs()
    if algo.scale:
        u = num_live_states(machine)
        kw["batch_size"] *= u
        kw["buffer_size"] *= u
    if algo.beta:
        kw["gradient_steps"] *= preset.beta
    # memory only: a ring that never wraps within the run behaves identically
    kw["buffer_size"] = int(min(kw["buffer_size"], total_steps * rows + 1))
    return kw


def build_dqn(algo: DeepAlgo, machine: Machine, env_id: str, preset: DeepHyper, seed: int,
              total_steps: int, n_envs: int = 1, env_kwargs: dict[str, Any] | None = None
              ) -> tuple[Any, CRAEnv]:
    """(SB3 DQN, generator env) for a non-hierarchical algorithm."""
    from stable_baselines3 import DQN

    products = Products.of(env_id, machine, env_kwargs, preset.obs_normalize,
                           preset.counter_encoding)
    gen_env = products.make()
    if not preset.segments:
        venv = vec_env([lambda i=i: products.make(seed + 1000 * i) for i in range(n_envs)])
        venv.seed(seed)
        kw = dqn_kwargs(algo, preset, machine, total_steps, rows_per_step(algo, gen_env))
        model = DQN("MlpPolicy", venv, seed=seed, device="cpu",
                    replay_buffer_class=CounterfactualReplayBuffer,
                    replay_buffer_kwargs={"generator": make_generator(algo, gen_env, preset)},
                    **kw)
        return model, gen_env
    refusal = lever_refusal(algo, preset)
    if refusal is not None:
        raise ValueError(refusal)
    dec = Decisions.of(preset, total_steps)

    def make(i: int) -> Any:
        env = products.make(seed + 1000 * i)
        return ActionRepeat(env, dec.repeat, preset.gamma) if dec.repeat > 1 else env

    venv = vec_env([lambda i=i: make(i) for i in range(n_envs)])
    venv.seed(seed)
    kw = dqn_kwargs(algo, preset, machine, dec.total, rows_per_step(algo, gen_env))
    kw["learning_starts"] = dec.learning_starts
    kw["target_update_interval"] = dec.target_update_interval
    model = DQN("MlpPolicy", venv, seed=seed, device="cpu",
                replay_buffer_class=CounterfactualReplayBuffer,
                replay_buffer_kwargs={"generator": SpanGenerator(algo, gen_env, preset),
                                      "discounts": True}, **kw)
    return model, gen_env


__all__ = ["build_dqn", "dqn_kwargs", "num_live_states"]
