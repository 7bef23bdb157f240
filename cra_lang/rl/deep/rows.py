"""Counterfactual replay rows of K environments' steps in one batched machine step.

The SB3 path asks a generator (`generators`) once per env step for that step's rows; the
lockstep trainer steps K environments at once, so `BatchedRows` builds all K row sets from one
`Machine.step_batch` over K x N source configurations (N rows per env step):

* "configs" (CDQN): the N live configurations of the fixed reachable set, the same for all K;
* "states" (CRM-DQN): every live machine state at each env's real counters;
* "none" (DQN): the real configuration only (N = 1).

+RS adds γΦ(u', c') − Φ(u, c) with the RS-CRA potential (`generators.make_generator` uses the
same potential).  Rows are kept as machine parts (state ids and counters), which the buffer
stores compactly and encodes into product observations only when a batch is sampled.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cra_lang.analysis.trap_state import DEFAULT_PENALTY
from cra_lang.machine.counterfactual import ReachableConfigurations
from cra_lang.machine.machine import Machine
from cra_lang.rl.registry import DeepAlgo
from cra_lang.rl.shaping import potential
from cra_lang.rl.tabular.lockstep_tables import label_table


@dataclass
class Rows:
    """One env step's rows of every env: sources, successors, rewards, terminal (K, N, ...).

    `real` (K, N) marks the rows whose source is the env's own configuration (None: not
    tracked, read as every row real).  `discount` (K, N) is each row's bootstrap discount
    γ^m when a row spans m env steps (`segments`); None: one env step, the learner's γ."""

    src_u: np.ndarray
    src_c: np.ndarray
    dst_u: np.ndarray
    dst_c: np.ndarray
    reward: np.ndarray
    terminal: np.ndarray
    real: np.ndarray | None = None
    discount: np.ndarray | None = None


class BatchedRows:
    """The row generator of one deep algorithm over K environments (see the module doc)."""

    def __init__(self, algo: DeepAlgo, machine: Machine, configs: object,
                 propositions: tuple[str, ...], gamma: float, omega: float,
                 mark_real: bool = False):
        self.algo, self.machine = algo, machine
        self.mark_real = mark_real  # fill Rows.real (SAC's actor_rows=real reads it)
        self.labels = label_table(machine, propositions)
        live = np.flatnonzero(~machine.terminal)
        self.k = machine.num_counters
        if algo.counterfactuals == "configs":
            if not isinstance(configs, ReachableConfigurations):
                raise ValueError("the deep lockstep trainer needs a finite reachable "
                                 "configuration set for CDQN; use --engine process")
            ids = configs.live_ids()
            self.fixed_u, self.fixed_c = configs.states[ids], configs.counters[ids]
            self.n = int(ids.size)
        elif algo.counterfactuals == "states":
            self.live, self.n = live, int(live.size)
        else:
            self.n = 1
        self.phi = None
        if algo.shaping:
            _, self.phi = potential("rs-cra", machine, gamma, omega, DEFAULT_PENALTY,
                                    machine.horizon)
        self.gamma = gamma
        self._fixed: tuple[np.ndarray, np.ndarray] | None = None
        self._flat: tuple[np.ndarray, np.ndarray] | None = None

    def label_of(self, masks: np.ndarray) -> np.ndarray:
        """Machine label indices of environment label bitmasks (K,)."""
        return self.labels[masks]

    def sources(self, u: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Source configurations (K, N) and (K, N, k) for the envs' real configurations."""
        kk = u.shape[0]
        if self.algo.counterfactuals == "configs":  # the same (read-only) arrays every step
            if self._fixed is None or self._fixed[0].shape[0] != kk:
                self._fixed = (np.broadcast_to(self.fixed_u, (kk, self.n)),
                               np.broadcast_to(self.fixed_c, (kk, self.n, self.k)))
            return self._fixed
        if self.algo.counterfactuals == "states":
            return (np.broadcast_to(self.live, (kk, self.n)),
                    np.broadcast_to(c[:, None, :], (kk, self.n, self.k)))
        return u[:, None], c[:, None, :]

    def __call__(self, u: np.ndarray, c: np.ndarray, labels: np.ndarray,
                 features: dict[str, np.ndarray] | None) -> Rows:
        """Every env's rows for one step: (K,) real states, (K, k) counters, (K,) labels."""
        su, sc = self.sources(u, c)
        kk, n = su.shape
        if self.algo.counterfactuals == "configs":  # fixed sources: flattened once per K
            if self._flat is None or self._flat[0].shape[0] != kk * n:
                self._flat = (su.reshape(-1), sc.reshape(kk * n, self.k))
            flat_u, flat_c = self._flat
        else:
            flat_u, flat_c = su.reshape(-1), sc.reshape(kk * n, self.k)
        lab = np.repeat(labels, n)
        feats = None if features is None else {
            name: np.repeat(v, n, axis=0) for name, v in features.items()}
        nu, nc, r, term = self.machine.step_batch(flat_u, flat_c, lab, feats)
        if self.phi is not None:
            r = r + self.phi.shaping(flat_u, flat_c, nu, nc, self.gamma)
        return Rows(su, sc, nu.reshape(kk, n), nc.reshape(kk, n, self.k),
                    r.reshape(kk, n), term.reshape(kk, n),
                    self.real(su, sc, u, c) if self.mark_real else None)

    def real(self, su: np.ndarray, sc: np.ndarray, u: np.ndarray, c: np.ndarray
             ) -> np.ndarray:
        """(K, N) whether each row's source is its env's real configuration (u, c)."""
        same = su == u[:, None]
        if self.algo.counterfactuals == "configs":
            same = same & (sc == c[:, None, :]).all(axis=-1)
        return same


__all__ = ["BatchedRows", "Rows"]
