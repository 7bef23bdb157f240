"""Greedy evaluation of a deep run: episodes on fixed seeds, and the callback that runs them.

As for the tabular learners (`cra_lang.rl.evaluation`), progress is judged only from separate
greedy episodes, never from ε-greedy training reward.
"""

from __future__ import annotations

from collections.abc import Callable

import gymnasium as gym

from cra_lang.machine.machine import Machine
from cra_lang.rl.product import CRAEnv

Evaluate = Callable[[], tuple[float, float, float]]


def machine_of(env: gym.Env) -> Machine:
    """The machine of a CRAEnv, or of the CRAEnv inside a wrapper."""
    while not isinstance(env, CRAEnv):
        env = env.env
    return env.machine


def greedy_episodes(policy: Callable, env: gym.Env, episodes: int,
                    seed: int, repeat: int = 1) -> tuple[float, float, float]:
    """Mean machine return, acceptance rate and progress over greedy episodes.

    Progress counts the steps on which the configuration changed to a non-rejecting one (for
    PuckWorld: tracking steps plus phase changes, 33 at most), so a sparse task that no agent
    completes yet still shows how far its greedy policy gets.  `repeat` k holds each greedy
    action for k env steps (action repeat: the policy decides as it was trained to).
    """
    total, wins, progress = 0.0, 0, 0
    m = machine_of(env)
    for ep in range(episodes):
        obs, info = env.reset(seed=seed + ep)
        conf = (info["machine_state"], tuple(info["counters"]))
        done = False
        ep_return = 0.0
        t = 0
        while not done:
            if t % repeat == 0:
                action = policy(obs)
            t += 1
            obs, r, term, trunc, info = env.step(action)
            total += r
            ep_return += r
            done = term or trunc
            nxt = (info["machine_state"], tuple(info["counters"]))
            progress += nxt != conf and not m.rejecting[nxt[0]]
            conf = nxt
        wins += bool(m.succeeded(conf[0], ep_return))
    return total / episodes, wins / episodes, progress / episodes


def greedy_evaluator(model, env: gym.Env, episodes: int, seed: int,
                     repeat: int = 1) -> Evaluate:
    """Greedy episodes of an SB3 model on `env`, seeds 10,000 + 100·seed onwards.

    Greedy is `deterministic=True`: the argmax for DQN, the mean action for SAC and PPO's
    continuous actions, the mode of PPO's categorical, the actor without noise for TD3.
    `repeat` holds each action for that many env steps (action repeat).
    """
    discrete = isinstance(env.action_space, gym.spaces.Discrete)

    def policy(obs):
        action = model.predict(obs, deterministic=True)[0]
        return int(action) if discrete else action

    def evaluate() -> tuple[float, float, float]:
        return greedy_episodes(policy, env, episodes, 10_000 + seed * 100, repeat)

    return evaluate


def eval_callback(evaluate: Evaluate, every: int, record: list, clock: int = 1):
    """An SB3 callback: greedy episodes every `every` of SB3's steps (decisions with action
    repeat), appended to `record` at `clock` env steps per SB3 step."""
    from stable_baselines3.common.callbacks import BaseCallback

    class EvalEvery(BaseCallback):
        """Greedy episodes every `every` env steps; results also go to the SB3 logger."""

        def _on_step(self) -> bool:
            if self.num_timesteps // every > len(record) - 1:
                ret, win, prog = evaluate()
                record.append((self.num_timesteps * clock, ret, win, prog))
                self.logger.record("eval/return", ret)
                self.logger.record("eval/success", win)
                self.logger.record("eval/progress", prog)
            return True

    return EvalEvery()


__all__ = ["Evaluate", "eval_callback", "greedy_episodes", "greedy_evaluator", "machine_of"]
