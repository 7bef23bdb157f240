"""The deep lockstep trainer: K seeds of DQN, CRM-DQN, CDQN(β) or their +RS variants at once.

One process trains K seeds of one algorithm as SB3's DQN would train each (Algorithms 3, 4):
K PuckWorlds stepped as one batch (`cra_lang.envs.vector_puck`), one batched machine step for
every seed's counterfactual rows (`rows`), K replay buffers (`replay`), K online and target
networks updated together (`stacked`), per-seed ε-greedy exploration, and greedy evaluation
per seed on the same episode seeds as the SB3 path (10,000 + 100·seed onwards).

The schedule is SB3's `DQN.learn` with one env per seed: random actions before
`learning_starts`, then ε-greedy with ε linear from 1 to `exploration_final_eps` over
`exploration_fraction` of the budget (updated after each step, as `_on_step` does); the target
network is copied every `target_update_interval` env steps; every `train_freq` env steps, once
more than `learning_starts` steps were taken, `gradient_steps` (× β for CDQN) gradient steps.
Batch and buffer are scaled by |U| as `dqn.dqn_kwargs` scales them.

Seed k's randomness comes only from generators keyed by k (network init, exploration,
sampling), and every tensor operation keeps seeds apart, so seed k's curve is the same alone
or in any batch (tests/rl/deep/test_lockstep.py); it differs from the SB3 path's curve, whose
random streams are SB3's.  HCRA-DQN and HRM-DQN stay on the SB3 path.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from cra_lang.envs.vector_puck import VectorPuckWorld
from cra_lang.machine.machine import Machine
from cra_lang.rl.deep.replay import StackedReplay
from cra_lang.rl.deep.rows import BatchedRows
from cra_lang.rl.deep.stacked import Layout, StackedQ, UpdateConfig, init_params
from cra_lang.rl.presets import DeepHyper
from cra_lang.rl.registry import DeepAlgo, deep_variant

BATCHED_ENVS = {"PuckWorld-v0": VectorPuckWorld}
EVAL_SEED_BASE = 10_000  # the SB3 path's greedy_evaluator seeds: 10,000 + 100·seed + episode
BLOCK = 4096  # env steps of pre-drawn exploration uniforms per seed


def supports(algo: str, env_id: str) -> bool:
    """Whether the lockstep trainer runs `algo` on `env_id` (non-hierarchical, batched env)."""
    try:
        a = deep_variant(algo)
    except ValueError:
        return False
    return not a.hierarchical and not a.continuous and env_id in BATCHED_ENVS


def resolve_device(name: str) -> torch.device:
    """"cpu", "cuda" or "auto" (cuda when present); ValueError for cuda without a GPU."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError("--device cuda: no CUDA device is available (use cpu or auto)")
    if name not in ("cpu", "cuda"):
        raise ValueError(f"unknown device {name!r} (cpu, cuda, auto)")
    return torch.device(name)


@dataclass(frozen=True)
class Plan:
    """What one algorithm's lockstep run is made of (sizes after |U| scaling and β)."""

    batch: int
    buffer_rows: int
    gradient_steps: int
    rows: int  # counterfactual rows per env step


def plan(algo: DeepAlgo, machine: Machine, hyper: DeepHyper, steps: int, rows: int) -> Plan:
    u = max(1, int((~machine.terminal).sum())) if algo.scale else 1
    grad = hyper.gradient_steps * (hyper.beta if algo.beta else 1)
    return Plan(hyper.batch_size * u, min(hyper.buffer_size * u, steps * rows + 1), grad, rows)


class SeedStreams:
    """Per-seed generators: exploration (2 uniforms per env step) and batch sampling."""

    def __init__(self, seeds: Sequence[int], batch: int):
        self.explore = [np.random.default_rng([int(s), 1]) for s in seeds]
        self.sample = [np.random.default_rng([int(s), 2]) for s in seeds]
        self.batch = batch
        self._block = np.zeros((len(seeds), 0, 2))
        self._at = 0

    def exploration(self) -> np.ndarray:
        """(K, 2) uniforms: ε test and random action of this step, per seed."""
        if self._at >= self._block.shape[1]:
            self._block = np.stack([g.random((BLOCK, 2)) for g in self.explore])
            self._at = 0
        out = self._block[:, self._at]
        self._at += 1
        return out

    def indices(self, size: int) -> np.ndarray:
        """(K, B) row indices uniform in [0, size), one draw per seed's own generator."""
        return np.stack([g.integers(0, size, self.batch) for g in self.sample])


def epsilon(hyper: DeepHyper, t: int, steps: int) -> float:
    """SB3's linear schedule at progress 1 - t/steps (exploration_initial_eps = 1)."""
    frac = hyper.exploration_fraction
    done = t / steps
    if frac <= 0 or done > frac:
        return hyper.exploration_final_eps
    return 1.0 + done * (hyper.exploration_final_eps - 1.0) / frac


class DeepLockstep:
    """K seeds of one deep algorithm, their envs, buffers and networks (see the module doc)."""

    def __init__(self, algo: DeepAlgo, machine: Machine, configs: Any, scale: float,
                 env_id: str, env_kwargs: dict[str, Any], hyper: DeepHyper,
                 seeds: Sequence[int], steps: int, device: torch.device):
        self.algo, self.machine, self.hyper, self.steps = algo, machine, hyper, steps
        self.seeds = [int(s) for s in seeds]
        k = len(self.seeds)
        self.env = BATCHED_ENVS[env_id](k, **env_kwargs)
        self.env_factory = lambda n: BATCHED_ENVS[env_id](n, **env_kwargs)
        self.gen = BatchedRows(algo, machine, configs, self.env.propositions, hyper.gamma,
                               hyper.omega)
        self.plan = plan(algo, machine, hyper, steps, self.gen.n)
        self.features = not machine.is_constant
        g = self.env.obs_dim
        self.replay = StackedReplay(k, self.plan.buffer_rows // self.gen.n, self.gen.n, g,
                                    machine.num_states, machine.num_counters, scale, device)
        sizes = (g + machine.num_states + machine.num_counters, *hyper.net_arch,
                 self.env.n_actions)
        cfg = UpdateConfig(hyper.gamma, hyper.learning_rate, tau=hyper.tau)
        self.q = StackedQ(Layout(sizes), init_params(Layout(sizes), self.seeds), cfg, device)
        self.streams = SeedStreams(self.seeds, self.plan.batch)
        self.device = device
        self.eps = 1.0
        self.updates = 0

    def encode(self, ground: np.ndarray, u: np.ndarray, c: np.ndarray) -> torch.Tensor:
        """Product observations (K, n, D) of ground (K, n, G) and configurations (K, n)."""
        r = self.replay
        return r.encode(torch.as_tensor(ground, device=self.device),
                        torch.as_tensor(u, device=self.device),
                        torch.as_tensor(c, device=self.device))

    def act(self, obs: np.ndarray, u: np.ndarray, c: np.ndarray, t: int) -> np.ndarray:
        """SB3's action choice per seed: random before learning_starts, then ε-greedy."""
        draw = self.streams.exploration()
        rand = np.minimum((draw[:, 1] * self.env.n_actions).astype(np.int64),
                          self.env.n_actions - 1)
        if t <= self.hyper.learning_starts:
            return rand
        greedy = self.q.greedy(self.encode(obs[:, None], u[:, None], c[:, None, :]))
        greedy = greedy[:, 0].cpu().numpy()
        return np.where(draw[:, 0] < self.eps, rand, greedy)

    def train(self) -> None:
        """`gradient_steps` SB3 gradient steps for every seed on its own sampled batches."""
        size = self.replay.size()
        for _ in range(self.plan.gradient_steps):
            idx = torch.as_tensor(self.streams.indices(size), device=self.device)
            self.q.update(*self.replay.sample(idx))
            self.updates += 1

    def after_step(self, t: int) -> None:
        """SB3's `_on_step` and train-frequency check after env step t."""
        h = self.hyper
        if t % max(h.target_update_interval, 1) == 0:
            self.q.sync_target()
        self.eps = epsilon(h, t, self.steps)
        if t % h.train_freq == 0 and t > h.learning_starts and self.replay.size() > 0:
            self.train()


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
    while live.any():
        x = agent.encode(obs.reshape(k, episodes, -1), u.reshape(k, episodes),
                         c.reshape(k, episodes, -1))
        actions = agent.q.greedy(x).reshape(-1).cpu().numpy()
        obs, masks, _, trunc = env.step(actions)
        feats = env.features() if agent.features else None
        nu, nc, r, term = m.step_batch(u, c, agent.gen.label_of(masks), feats)
        changed = (nu != u) | (nc != c).any(axis=1)
        ret += np.where(live, r, 0.0)
        prog += live & changed & ~m.rejecting[nu]
        u, c = np.where(live, nu, u), np.where(live[:, None], nc, c)
        live &= ~(term | trunc)
    shape = (k, episodes)
    return {"return": ret.reshape(shape).mean(1), "success": m.accepting[u].reshape(shape).mean(1),
            "progress": prog.reshape(shape).mean(1)}


def run(agent: DeepLockstep, eval_every: int, episodes: int,
        progress: Callable[[int], None] | None = None) -> tuple[list[tuple[int, dict]], float,
                                                                float]:
    """Train for the budget; (evaluations, wall seconds, evaluation seconds)."""
    m, env, k = agent.machine, agent.env, len(agent.seeds)
    evals: list[tuple[int, dict]] = []
    eval_s = 0.0

    def evaluate(t: int) -> None:
        nonlocal eval_s
        t0 = time.perf_counter()
        evals.append((t, greedy_eval(agent, episodes)))
        eval_s += time.perf_counter() - t0
        if progress is not None and t > 0:
            progress(t)

    start = time.perf_counter()
    evaluate(0)
    obs = env.reset(seeds=agent.seeds)
    u0, c0 = m.initial()
    u = np.full(k, u0, dtype=np.int64)
    c = np.tile(np.asarray(c0, dtype=np.int64), (k, 1))
    for t in range(1, agent.steps + 1):
        actions = agent.act(obs, u, c, t)
        nxt, masks, _, trunc = env.step(actions)
        feats = env.features() if agent.features else None
        labels = agent.gen.label_of(masks)
        agent.replay.add(obs, actions, nxt, agent.gen(u, c, labels, feats))
        u, c, _, term = m.step_batch(u, c, labels, feats)
        agent.after_step(t)
        done = term | trunc
        if done.any():
            nxt = env.reset(mask=done)
            u[done], c[done] = u0, np.asarray(c0, dtype=np.int64)
        obs = nxt
        if t % eval_every == 0 or t == agent.steps:
            evaluate(t)
    return evals, time.perf_counter() - start, eval_s


def build(config: Any, algo: str, seeds: Sequence[int], device: torch.device) -> DeepLockstep:
    """The lockstep trainer of `algo`'s seeds under an `ExperimentConfig`-shaped `config`."""
    from dataclasses import replace

    from cra_lang.api import compile as compile_spec
    from cra_lang.api import load
    from cra_lang.rl.deep.env import Products

    task = compile_spec(load(config.spec_text, file=config.spec_path))
    products = Products.of(config.env_id, task, config.env_kwargs)
    hyper = replace(DeepHyper(**config.hypers[algo]), eval_every=config.eval_every,
                    eval_episodes=config.eval_episodes)
    return DeepLockstep(deep_variant(algo), task, products.make().configs, products.scale,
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
    facts = {"engine": "lockstep", "device": str(device), "batch": len(seeds),
             "updates": agent.updates, "rows_per_step": agent.gen.n}
    return [{"seed": seed, "steps": [t for t, _ in evals],
             "returns": [float(e["return"][i]) for _, e in evals],
             "success": [float(e["success"][i]) for _, e in evals],
             "progress": [float(e["progress"][i]) for _, e in evals],
             "wall_s": wall, "env_steps_per_s": config.steps / max(wall - eval_s, 1e-9),
             "facts": facts} for i, seed in enumerate(seeds)]


__all__ = ["DeepLockstep", "build", "greedy_eval", "plan", "resolve_device", "run", "supports",
           "train_deep_lockstep"]
