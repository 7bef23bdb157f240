"""Greedy evaluation and the learning-curve metrics derived from it.

Convergence is judged only from separate greedy episodes on fixed seeds, never from ε-greedy
training reward; success means the *task* machine (not the machine a variant learns on, e.g. a
trap-state CRA or an emulating RM) reached an accepting state.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cra_lang.machine.machine import Machine
from cra_lang.rl.labels import LabelReader


@dataclass(frozen=True)
class EvalResult:
    success: float
    ret: float
    length: float
    success_length: float  # mean length of the successful episodes (nan if none)


def run_episode(policy, task: Machine, labels: LabelReader, env, seed: int
                ) -> tuple[bool, float, int]:
    """One greedy episode: (succeeded, task return, steps); see `Machine.succeeded`."""
    obs, _ = env.reset(seed=seed)
    policy.reset(obs)
    u, c = task.initial()
    total, t = 0.0, 0
    while True:
        action = policy.act(obs)
        obs, _, terminated, truncated, info = env.step(action)
        t += 1
        feats = info.get("features")
        u, c, r = task.step(u, c, labels(info["labels"]), feats)
        total += r
        if task.terminal[u] or terminated or truncated:
            return bool(task.succeeded(u, total)), total, t
        policy.advance(info["labels"], feats)


def evaluate(agent, task: Machine, env, seeds, rng_seed: int = 0) -> EvalResult:
    """Run the agent's greedy policy once per seed (ties broken by a fixed-seed generator)."""
    policy = agent.policy(np.random.default_rng(rng_seed))
    labels = LabelReader(task)
    res = [run_episode(policy, task, labels, env, int(s)) for s in seeds]
    ok = np.array([r[0] for r in res])
    lengths = np.array([r[2] for r in res], dtype=np.float64)
    return EvalResult(float(ok.mean()), float(np.mean([r[1] for r in res])),
                      float(lengths.mean()),
                      float(lengths[ok].mean()) if ok.any() else float("nan"))


def steps_to_solve(steps, success) -> int | None:
    """First evaluation step from which greedy succeeds on every episode and keeps doing so."""
    s = np.asarray(success, dtype=np.float64)
    if s.size == 0 or s[-1] < 1.0:
        return None
    failing = np.flatnonzero(s < 1.0)
    first = 0 if failing.size == 0 else int(failing[-1]) + 1
    return int(np.asarray(steps)[first])


def steps_to_optimal(steps, success, success_length, optimal: float) -> int | None:
    """First evaluation from which greedy always succeeds *in `optimal` steps* (Experiment 1).

    `success_length` is the mean length of an evaluation's successful episodes; with success 1
    and no episode shorter than the optimum, a mean equal to it means every episode was optimal.
    """
    s = np.asarray(success, dtype=np.float64)
    lengths = np.array([np.inf if v is None else v for v in success_length], dtype=np.float64)
    ok = (s >= 1.0) & (lengths <= optimal + 1e-9)
    if ok.size == 0 or not ok[-1]:
        return None
    failing = np.flatnonzero(~ok)
    first = 0 if failing.size == 0 else int(failing[-1]) + 1
    return int(np.asarray(steps)[first])


def area_under_curve(steps, success) -> float:
    """Mean success over training (trapezoid area / steps covered), in [0, 1]."""
    x = np.asarray(steps, dtype=np.float64)
    y = np.asarray(success, dtype=np.float64)
    if x.size < 2 or x[-1] == x[0]:
        return float(y.mean()) if y.size else 0.0
    area = float(np.sum((y[1:] + y[:-1]) * np.diff(x)) / 2.0)
    return area / float(x[-1] - x[0])
