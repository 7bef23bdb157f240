"""Pieces every tabular learner shares: ε schedules, growing Q-tables, greedy, configuration ids.

Kept apart from the algorithms so that QL/CQL/CRM (`qlearning`) and HCRA/HRM (`hierarchical`)
differ only in what they learn, not in how they read labels (`cra_lang.rl.labels`) or explore.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from cra_lang.machine.machine import Machine
from cra_lang.rl.labels import LabelReader


@dataclass(frozen=True)
class EpsilonSchedule:
    """Linear decay from `start` to `end` over `decay_steps` env steps, then constant.

    `decay_steps == 0` gives a fixed ε (the reward_machines default of 0.1).
    """

    start: float
    end: float
    decay_steps: int = 0

    def __call__(self, step: int) -> float:
        if self.decay_steps <= 0:
            return self.start
        frac = min(1.0, step / self.decay_steps)
        return self.start + frac * (self.end - self.start)

    def at(self, steps: np.ndarray) -> np.ndarray:
        """`self(step)` at every step of `steps` in one pass, equal bit for bit.

        The same float64 operations in the same order (an int / int true division is the
        correctly rounded quotient in Python as in numpy; min(1.0, x) and np.minimum agree),
        so the lockstep engine's block of ε values matches the single-seed learner's.
        """
        steps = np.asarray(steps, dtype=np.int64)
        if self.decay_steps <= 0:
            return np.full(steps.shape, float(self.start))
        frac = np.minimum(1.0, steps / self.decay_steps)
        return self.start + frac * (self.end - self.start)


class GrowingTable:
    """A float array whose leading axis grows (capacity doubling) as configurations appear.

    Q-tables are indexed [configuration id, ...]; the set of configurations is not known in
    advance when they are collected as first seen, so rows are added lazily at `init`.
    """

    def __init__(self, shape_tail: tuple[int, ...], init: float, capacity: int = 8):
        self.init = float(init)
        self.data = np.full((capacity, *shape_tail), self.init, dtype=np.float64)

    def ensure(self, n: int) -> np.ndarray:
        """Make rows 0..n-1 exist; returns the (possibly reallocated) array."""
        cap = self.data.shape[0]
        if n > cap:
            new_cap = max(n, 2 * cap)
            grown = np.full((new_cap, *self.data.shape[1:]), self.init, dtype=np.float64)
            grown[:cap] = self.data
            self.data = grown
        return self.data

    def nbytes(self, n: int) -> int:
        """Memory of the first n rows (what the learner really uses)."""
        return int(n * np.prod(self.data.shape[1:]) * self.data.itemsize)


def greedy(values: np.ndarray, rng: np.random.Generator) -> int:
    """argmax with uniform tie-breaking: untrained (all-equal) rows act randomly, not 'up'."""
    best = values.max()
    ties = np.flatnonzero(values == best)
    return int(ties[0]) if ties.size == 1 else int(ties[rng.integers(ties.size)])


def epsilon_greedy(values: np.ndarray, eps: float, rng: np.random.Generator) -> int:
    if eps > 0.0 and rng.random() < eps:
        return int(rng.integers(values.shape[0]))
    return greedy(values, rng)


class ConfigurationLearner:
    """What QL/CQL/CRM and HCRA/HRM share: labels, configuration ids, shaping γ, statistics.

    Configuration ids come from the learner's configuration set; a dict caches them per
    (state, counters) so the per-step cost is one lookup, and `grow_tables` lets a learner
    extend its tables when a new configuration appears.
    """

    def setup_learner(self, machine: Machine, n_obs: int, n_actions: int, params: Any,
               rng: np.random.Generator, potential: Any, configs: Any) -> None:
        self.machine, self.params, self.rng = machine, params, rng
        self.n_obs, self.n_actions = n_obs, n_actions
        self.labels = LabelReader(machine)
        self.configs = configs
        self.potential = potential
        self.shaping_gamma = params.gamma if params.shaping_gamma is None else params.shaping_gamma
        self._ids: dict[tuple[int, tuple[int, ...]], int] = {}
        self.flux = 0.0  # reward that entered updates (Figure 4.10)
        self.updates = 0
        self.step_count = 0

    def grow_tables(self) -> None:
        """Make the tables cover every configuration (or option) the set now holds."""
        raise NotImplementedError

    def known_id(self, u: int, c: tuple[int, ...]) -> int | None:
        """The id the learner gave configuration <u, c>, None if it never met it."""
        return self._ids.get((u, c))

    def config_id(self, u: int, c: tuple[int, ...]) -> int:
        key = (u, c)
        cid = self._ids.get(key)
        if cid is None:
            cid = int(self.configs.observe(u, c)[0])
            self._ids[key] = cid
            self.grow_tables()
        return cid
