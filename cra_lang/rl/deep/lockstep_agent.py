"""One deep lockstep agent: K seeds of DQN, CRM-DQN, CDQN(β) or +RS, as SB3's DQN trains each.

`DeepLockstep` holds the K environments, counterfactual row generator, replay buffers,
networks and per-seed random streams of one run; `lockstep.run` drives it (see `lockstep`'s
module doc for the schedule).  Separate from `lockstep` so that `lockstep_options` can extend
the agent and `lockstep.build` can choose between the two without an import cycle.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from cra_lang.envs.vector_box import box_lanes
from cra_lang.machine.machine import Machine
from cra_lang.rl.deep.normalize import scaled_batches
from cra_lang.rl.deep.replay import CounterColumns, StackedReplay
from cra_lang.rl.deep.rows import BatchedRows
from cra_lang.rl.deep.segments import Decisions, SpanWindow, lever_refusal
from cra_lang.rl.deep.stacked import Layout, StackedQ, UpdateConfig, init_params
from cra_lang.rl.encoding import counter_code
from cra_lang.rl.presets import DeepHyper
from cra_lang.rl.registry import DeepAlgo

BLOCK = 4096  # env steps of pre-drawn exploration uniforms per seed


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
    """Per-seed generators: exploration (2 uniforms per env step) and batch sampling.

    `keys` name the two streams of each seed (a second network of the seed uses other keys).
    """

    def __init__(self, seeds: Sequence[int], batch: int, keys: tuple[int, int] = (1, 2)):
        self.explore = [np.random.default_rng([int(s), keys[0]]) for s in seeds]
        self.sample = [np.random.default_rng([int(s), keys[1]]) for s in seeds]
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


def update_config(hyper: DeepHyper) -> UpdateConfig:
    """The gradient step's settings a deep preset gives (SB3's DQN defaults for the rest)."""
    return UpdateConfig(hyper.gamma, hyper.learning_rate, tau=hyper.tau,
                        double_q=bool(hyper.double_q))


class DeepLockstep:
    """K seeds of one deep algorithm, their envs, buffers and networks (see the module doc)."""

    def __init__(self, algo: DeepAlgo, machine: Machine, configs: Any, scale: float,
                 env_id: str, env_kwargs: dict[str, Any], hyper: DeepHyper,
                 seeds: Sequence[int], steps: int, device: torch.device):
        k = self._start(algo, machine, hyper, seeds, steps, env_id, env_kwargs, device)
        self._buffers(BatchedRows(algo, machine, configs, self.env.propositions, hyper.gamma,
                                  hyper.omega), k, scale)
        g = self.env.obs_dim
        sizes = (g + machine.num_states + self.counter_width, *hyper.net_arch,
                 self.env.n_actions)
        self.q = StackedQ(Layout(sizes), init_params(Layout(sizes), self.seeds),
                          update_config(hyper), device)
        self.streams = SeedStreams(self.seeds, self.plan.batch)

    def _start(self, algo: DeepAlgo, machine: Machine, hyper: DeepHyper, seeds: Sequence[int],
               steps: int, env_id: str, env_kwargs: dict[str, Any],
               device: torch.device) -> int:
        """What every lockstep agent holds first: the run's settings and K envs (`box_lanes`)."""
        refusal = lever_refusal(algo, hyper)
        if refusal is not None:
            raise ValueError(refusal)
        self.algo, self.machine, self.hyper, self.steps = algo, machine, hyper, steps
        self.seeds = [int(s) for s in seeds]
        self.env_id, self.env_kwargs = env_id, dict(env_kwargs)
        # the decision clock (action repeat k: k env steps per decision; k = 1: env steps)
        self.decisions = Decisions.of(hyper, steps)
        self.env = box_lanes(env_id, env_kwargs, len(self.seeds))
        self._eval_envs: dict[int, Any] = {}
        self.device, self.eps, self.updates = device, 1.0, 0
        # how counters reach the networks (counter_encoding; None: counters / scale)
        self.code = counter_code(machine, hyper.counter_encoding)
        self.columns = None if self.code is None else CounterColumns(self.code, device)
        self.counter_width = machine.num_counters if self.code is None else self.code.width
        # ground-observation scaling (obs_normalize; "off" leaves both as they are)
        self.env, self._make_lanes = scaled_batches(
            self.env, lambda n: box_lanes(env_id, env_kwargs, n), hyper.obs_normalize, env_id,
            env_kwargs)
        return len(self.seeds)

    def _buffers(self, gen: Any, k: int, scale: float, **replay: Any) -> None:
        """The row generator, the run's plan and the K stacked buffers it sizes (`replay`:
        StackedReplay's optional arguments, e.g. an encoder or float actions)."""
        m, h = self.machine, self.hyper
        self.gen = gen
        # one replay slot per decision (per env step unless action repeat)
        self.plan = plan(self.algo, m, h, self.decisions.total, gen.n)
        self.features = not m.is_constant
        self.replay = StackedReplay(k, self.plan.buffer_rows // gen.n, gen.n, self.env.obs_dim,
                                    m.num_states, m.num_counters, scale, self.device,
                                    discounts=h.segments, columns=self.columns, **replay)
        # rows spanning several env steps (`segments`): the last n decisions and their rows
        self.window = SpanWindow(gen, h.gamma, k, h.n_step,
                                 self.env.obs_dim) if h.segments else None

    def env_factory(self, n: int) -> Any:
        """`n` evaluation lanes (scaled as the training lanes are), made once per size: every
        evaluation reseeds all of them."""
        if n not in self._eval_envs:
            self._eval_envs[n] = self._make_lanes(n)
        return self._eval_envs[n]

    def encode(self, ground: np.ndarray, u: np.ndarray, c: np.ndarray) -> torch.Tensor:
        """Product observations (K, n, D) of ground (K, n, G) and configurations (K, n)."""
        r = self.replay
        return r.encode(torch.as_tensor(ground, device=self.device),
                        torch.as_tensor(u, device=self.device),
                        torch.as_tensor(c, device=self.device))

    def act(self, obs: np.ndarray, u: np.ndarray, c: np.ndarray, t: int) -> np.ndarray:
        """SB3's action choice per seed at decision t: random before learning_starts, then
        ε-greedy."""
        draw = self.streams.exploration()
        rand = np.minimum((draw[:, 1] * self.env.n_actions).astype(np.int64),
                          self.env.n_actions - 1)
        if t <= self.decisions.learning_starts:
            return rand
        greedy = self.q.greedy(self.encode(obs[:, None], u[:, None], c[:, None, :]))
        greedy = greedy[:, 0].cpu().numpy()
        return np.where(draw[:, 0] < self.eps, rand, greedy)

    def store(self, obs: np.ndarray, actions: np.ndarray, nxt: np.ndarray, u: np.ndarray,
              c: np.ndarray, labels: np.ndarray, feats: dict[str, np.ndarray] | None,
              ground_term: np.ndarray) -> None:
        """Add every seed's counterfactual rows of this env step to its buffer; a ground
        termination ends every row of its seed (CRAEnv.counterfactual_experience)."""
        rows = self.gen(u, c, labels, feats)
        if ground_term.any():
            rows.terminal = rows.terminal | ground_term[:, None]
        self.replay.add(obs, actions, nxt, rows)

    def store_span(self) -> None:
        """After a decision (`segments`): the rows of decision d − n + 1, once there is one."""
        span = self.window.oldest()
        if span is not None:
            self.replay.add(span.ground, span.action, span.next_ground, span.rows)

    def advance(self, nxt: np.ndarray, nu: np.ndarray, nc: np.ndarray, reward: np.ndarray,
                term: np.ndarray, trunc: np.ndarray) -> None:
        """After the machine step (before resets): nothing to do without options."""

    def begin(self, obs: np.ndarray, u: np.ndarray, c: np.ndarray, mask: np.ndarray) -> None:
        """After (re)setting the envs in `mask`: nothing to do without options."""

    def greedy_policy(self, episodes: int) -> Callable[[np.ndarray, np.ndarray, np.ndarray],
                                                       np.ndarray]:
        """Greedy actions (K·E,) of K × `episodes` evaluation lanes from (obs, u, c)."""
        k = len(self.seeds)

        def act(obs: np.ndarray, u: np.ndarray, c: np.ndarray) -> np.ndarray:
            return self.greedy_actions(self.encode(
                obs.reshape(k, episodes, -1), u.reshape(k, episodes), c.reshape(k, episodes, -1)))
        return act

    def greedy_actions(self, x: torch.Tensor) -> np.ndarray:
        """The env actions (K·E, ...) of network inputs x (K, E, D): argmax Q here."""
        return self.q.greedy(x).reshape(-1).cpu().numpy()

    def train(self) -> None:
        """`gradient_steps` SB3 gradient steps for every seed on its own sampled batches."""
        size = self.replay.size()
        spans = self.replay.discounts
        for _ in range(self.plan.gradient_steps):
            batch = self.replay.sample(self.streams.indices(size), with_discount=spans)
            self.q.update(*batch[:5], discount=batch[5] if spans else None)
            self.updates += 1

    def after_step(self, t: int) -> None:
        """SB3's `_on_step` and train-frequency check after decision t (env step t unless
        action repeat; `segments.Decisions` converts the intervals)."""
        d = self.decisions
        if t % d.target_update_interval == 0:
            self.q.sync_target()
        self.eps = epsilon(self.hyper, t, d.total)
        if t % d.train_freq == 0 and t > d.learning_starts and self.replay.size() > 0:
            self.train()


__all__ = ["DeepLockstep", "Plan", "SeedStreams", "epsilon", "plan"]
