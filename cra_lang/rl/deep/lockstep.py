"""The deep lockstep trainer: K seeds of DQN, CRM-DQN, CDQN(β) or their +RS variants at once.

(SAC, c-SAC and CRM-SAC run through the same loop with `lockstep_sac.SACLockstep` as the agent;
HCRA-DQN and HRM-DQN with `lockstep_options.OptionLockstep`.)

One process trains K seeds of one algorithm as SB3's DQN would train each (Algorithms 3, 4):
K environments stepped together (`cra_lang.envs.vector_box.box_lanes`: PuckWorld batched in
numpy, any other Box-observation labelled env as one instance per seed; an episode ends when
the machine or the ground env terminates, or the ground env truncates, as `CRAEnv`'s
episodes do), one batched machine step for every seed's counterfactual rows (`rows`), K
replay buffers (`replay`), K online and target networks updated together (`stacked`),
per-seed ε-greedy exploration, and greedy evaluation per seed on the same episode seeds as the
SB3 path (10,000 + 100·seed onwards).

The schedule is SB3's `DQN.learn` with one env per seed: random actions before
`learning_starts`, then ε-greedy with ε linear from 1 to `exploration_final_eps` over
`exploration_fraction` of the budget (updated after each step, as `_on_step` does); the target
network is copied every `target_update_interval` env steps; every `train_freq` env steps, once
more than `learning_starts` steps were taken, `gradient_steps` (× β for CDQN) gradient steps.
Batch and buffer are scaled by |U| as `dqn.dqn_kwargs` scales them.

Seed k's randomness comes only from generators keyed by k (network init, exploration,
sampling), and every tensor operation keeps seeds apart, so seed k's curve is the same alone
or in any batch (tests/rl/deep/test_lockstep.py); it differs from the SB3 path's curve, whose
random streams are SB3's.  HCRA-DQN and HRM-DQN (the option layer) extend this trainer in
`lockstep_options`, through the hooks `store`, `advance`, `begin` and `greedy_policy`.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch

from cra_lang.envs.vector_box import supports_box_lanes
from cra_lang.rl.deep import numerics
from cra_lang.rl.deep.lockstep_agent import (
    DeepLockstep,
    Plan,
    SeedStreams,
    epsilon,
    plan,
)
from cra_lang.rl.deep.segments import decisions_for
from cra_lang.rl.presets import DeepHyper
from cra_lang.rl.registry import deep_variant

EVAL_SEED_BASE = 10_000  # the SB3 path's greedy_evaluator seeds: 10,000 + 100·seed + episode


def supports(algo: str, env_id: str, env_kwargs: dict[str, Any] | None = None) -> bool:
    """Whether the lockstep trainer runs `algo` on `env_id`: a discrete-action deep algorithm
    on an env `vector_box.box_lanes` can build (batched, or generic lanes), or a SAC-learner
    one on generic lanes with Box actions."""
    try:
        a = deep_variant(algo)
    except ValueError:
        return False
    kind = a.lockstep_actions
    return kind is not None and supports_box_lanes(env_id, env_kwargs, kind)


def resolve_device(name: str) -> torch.device:
    """"cpu", "cuda" or "auto" (cuda when present); ValueError for cuda without a GPU."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError("--device cuda: no CUDA device is available (use cpu or auto)")
    if name not in ("cpu", "cuda"):
        raise ValueError(f"unknown device {name!r} (cpu, cuda, auto)")
    return torch.device(name)




def greedy_eval(agent: DeepLockstep, episodes: int) -> dict[str, np.ndarray]:
    """Greedy episodes of every seed at once: mean return, success and progress per seed."""
    m, k = agent.machine, len(agent.seeds)
    env = agent.env_factory(k * episodes)
    seeds = [EVAL_SEED_BASE + 100 * s + e for s in agent.seeds for e in range(episodes)]
    obs = env.reset(seeds=seeds)
    u0, c0 = m.initial()
    u = np.full(k * episodes, u0, dtype=np.int64)
    c = np.tile(np.asarray(c0, dtype=np.int64), (k * episodes, 1))
    ret = np.zeros(k * episodes)
    prog = np.zeros(k * episodes)
    live = np.ones(k * episodes, dtype=bool)
    policy = agent.greedy_policy(episodes)
    repeat, i = agent.decisions.repeat, 0
    while live.any():
        if i % repeat == 0:  # action repeat: the greedy policy decides every k env steps too
            actions = policy(obs, u, c)
        i += 1
        obs, masks, ground_term, trunc = env.step(actions)
        feats = env.features() if agent.features else None
        nu, nc, r, term = m.step_batch(u, c, agent.gen.label_of(masks), feats)
        term = term | ground_term  # CRAEnv's terminated
        changed = (nu != u) | (nc != c).any(axis=1)
        ret += np.where(live, r, 0.0)
        prog += live & changed & ~m.rejecting[nu]
        u, c = np.where(live, nu, u), np.where(live[:, None], nc, c)
        live &= ~(term | trunc)
    shape = (k, episodes)
    return {"return": ret.reshape(shape).mean(1), "success": m.accepting[u].reshape(shape).mean(1),
            "progress": prog.reshape(shape).mean(1)}


def run(agent: DeepLockstep, eval_every: int, episodes: int,
        progress: Callable[[int], None] | None = None, evaluate_runs: bool = True
        ) -> tuple[list[tuple[int, dict]], float, float]:
    """Train for the budget; (evaluations, wall seconds, evaluation seconds).

    `evaluate_runs` False trains without greedy evaluations (the benchmarks time training).
    """
    m, env, k = agent.machine, agent.env, len(agent.seeds)
    evals: list[tuple[int, dict]] = []
    eval_s = 0.0

    def evaluate(t: int) -> None:
        nonlocal eval_s
        if not evaluate_runs:
            return
        t0 = time.perf_counter()
        evals.append((t, greedy_eval(agent, episodes)))
        eval_s += time.perf_counter() - t0
        if progress is not None and t > 0:
            progress(t)

    start = time.perf_counter()
    evaluate(0)
    if agent.window is not None:  # action repeat or n-step returns
        run_decisions(agent, evaluate, eval_every)
        return evals, time.perf_counter() - start, eval_s
    obs = env.reset(seeds=agent.seeds)
    u0, c0 = m.initial()
    u = np.full(k, u0, dtype=np.int64)
    c = np.tile(np.asarray(c0, dtype=np.int64), (k, 1))
    agent.begin(obs, u, c, np.ones(k, dtype=bool))
    for t in range(1, agent.steps + 1):
        actions = agent.act(obs, u, c, t)
        nxt, masks, ground_term, trunc = env.step(actions)
        feats = env.features() if agent.features else None
        labels = agent.gen.label_of(masks)
        agent.store(obs, actions, nxt, u, c, labels, feats, ground_term)
        u, c, r, term = m.step_batch(u, c, labels, feats)
        term = term | ground_term  # CRAEnv's terminated: the machine's or the ground env's
        agent.advance(nxt, u, c, r, term, trunc)
        done = term | trunc
        if done.any():  # before the training of step t, as SB3's vec env resets inside step
            nxt = env.reset(mask=done)
            u[done], c[done] = u0, np.asarray(c0, dtype=np.int64)
            agent.begin(nxt, u, c, done)
        agent.after_step(t)
        obs = nxt
        if t % eval_every == 0 or t == agent.steps:
            evaluate(t)
    return evals, time.perf_counter() - start, eval_s


def run_decisions(agent: DeepLockstep, evaluate: Callable[[int], None],
                  eval_every: int) -> None:
    """`run`'s loop with action repeat or n-step returns (`segments`: the semantics).

    Every lane decides at the start of a decision and holds its action for k env steps; the
    machine steps on each.  A lane whose episode ends m < k steps in stays in its final state
    (stepped, but nothing of it is read) until the decision ends, when it is reset and its next
    episode starts with the next decision.  After each decision the lanes emit the rows of
    decision d − n + 1 (`DeepLockstep.store_span`), then `after_step(d)` runs the schedule on
    the decision clock and greedy evaluations fall every ⌈eval_every / k⌉ decisions, recorded
    at k · d env steps.
    """
    m, env, win, dec = agent.machine, agent.env, agent.window, agent.decisions
    k = len(agent.seeds)
    every = max(1, decisions_for(eval_every, dec.repeat))
    obs = env.reset(seeds=agent.seeds)
    u0, c0 = m.initial()
    u = np.full(k, u0, dtype=np.int64)
    c = np.tile(np.asarray(c0, dtype=np.int64), (k, 1))
    for d in range(1, dec.total + 1):
        actions = agent.act(obs, u, c, d)
        win.open(obs, actions, u, c)
        live = np.ones(k, dtype=bool)
        ended = np.zeros(k, dtype=bool)
        ground_end = np.zeros(k, dtype=bool)
        last = obs.copy()  # each lane's ground observation at its segment's end
        for _ in range(dec.repeat):
            nxt, masks, ground_term, trunc = env.step(actions)
            feats = env.features() if agent.features else None
            labels = agent.gen.label_of(masks)
            win.record(labels, feats, live)
            nu, nc, _, term = m.step_batch(u, c, labels, feats, with_rewards=False)
            term = term | ground_term  # CRAEnv's terminated
            u, c = np.where(live, nu, u), np.where(live[:, None], nc, c)
            last[live] = nxt[live]
            over = live & (term | trunc)
            ground_end |= over & ground_term
            ended |= over
            live &= ~over
            if not live.any():
                break
        win.close(last, ended, ground_end)
        agent.store_span()
        obs = last
        if ended.any():  # every lane not reset is at its segment's end already
            obs = env.reset(mask=ended)
            u[ended], c[ended] = u0, np.asarray(c0, dtype=np.int64)
        agent.after_step(d)
        if d % every == 0 or d == dec.total:
            evaluate(dec.env_steps(d))


def build(config: Any, algo: str, seeds: Sequence[int], device: torch.device) -> DeepLockstep:
    """The lockstep trainer of `algo`'s seeds under an `ExperimentConfig`-shaped `config`."""
    from dataclasses import replace

    from cra_lang.api import compile as compile_spec
    from cra_lang.api import load
    from cra_lang.rl.deep.env import Products
    # before the run's first torch operation: MKL and ATen read their settings lazily
    numerics.ensure(getattr(config, "numerics", None))
    task = compile_spec(load(config.spec_text, file=config.spec_path,
                             params=getattr(config, "params", None)))
    products = Products.of(config.env_id, task, config.env_kwargs)
    hyper = replace(DeepHyper(**config.hypers[algo]), eval_every=config.eval_every,
                    eval_episodes=config.eval_episodes)
    a = deep_variant(algo)
    if a.learner == "sac":
        from cra_lang.rl.deep.lockstep_sac import SACLockstep

        return SACLockstep(a, task, products.make().configs, products.scale, config.env_id,
                           dict(config.env_kwargs), hyper, seeds, config.steps, device)
    if a.hierarchical:
        from cra_lang.rl.deep.lockstep_options import OptionLockstep

        return OptionLockstep(a, task, products.make(), products.scale, config.env_id,
                              dict(config.env_kwargs), hyper, seeds, config.steps, device)
    return DeepLockstep(a, task, products.make().configs, products.scale,
                        config.env_id, dict(config.env_kwargs), hyper, seeds, config.steps,
                        device)


def train_deep_lockstep(config: Any, algo: str, seeds: Sequence[int],
                        progress: Callable[[int], None] | None = None) -> list[dict[str, Any]]:
    """Train `algo` for every seed in lockstep; one greedy-evaluation curve per seed.

    `config` is an `ExperimentConfig` (read: spec_text, spec_path, env_id, env_kwargs,
    hypers[algo], steps, eval_every, eval_episodes, device).  Each curve: steps, returns,
    success, progress (as `train.Curve`), wall_s and env_steps_per_s of the whole batch, and
    the engine's facts.  Torch runs on one thread (the host's cores go to workers).
    """
    seeds = [int(s) for s in seeds]
    if not seeds:
        return []
    torch.set_num_threads(1)
    device = resolve_device(getattr(config, "device", "cpu"))
    agent = build(config, algo, seeds, device)
    evals, wall, eval_s = run(agent, config.eval_every, config.eval_episodes, progress)
    clock = agent.decisions.env_steps(agent.decisions.total)  # = steps unless action repeat
    facts = {"engine": "lockstep", "device": str(device), "batch": len(seeds),
             "updates": agent.updates, "rows_per_step": agent.gen.n,
             "numerics": numerics.ensure(getattr(config, "numerics", None)).describe()}
    if hasattr(agent, "high"):  # HCRA-DQN / HRM-DQN: the policy over options' gradient steps
        facts["high_updates"] = agent.high.updates
    return [{"seed": seed, "steps": [t for t, _ in evals],
             "returns": [float(e["return"][i]) for _, e in evals],
             "success": [float(e["success"][i]) for _, e in evals],
             "progress": [float(e["progress"][i]) for _, e in evals],
             "wall_s": wall, "env_steps_per_s": clock / max(wall - eval_s, 1e-9),
             "facts": facts} for i, seed in enumerate(seeds)]


__all__ = ["DeepLockstep", "Plan", "SeedStreams", "build", "epsilon", "greedy_eval",
           "plan", "resolve_device", "run", "supports",
           "train_deep_lockstep"]
