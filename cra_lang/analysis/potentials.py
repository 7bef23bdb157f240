"""Reward-shaping potentials Φ(u, c) for learning code (Bester 2024, Sections 6.2-6.3).

Four constructions, all returning a vectorised `Potential`:

(a) `rs_cra_potential` — RS-CRA as the thesis describes it (Section 6.3.1, Algorithm 8): the
    configuration graph (Definition 5) of the trap-state CRA (Definition 4), weights negated and
    shifted by |min|, Dijkstra distance ℓ to an accepting terminal, Φ = -ω·ℓ.  Shifting by
    c = |min(-w)| makes every edge cost c - w ≥ 0, so ℓ = min over paths of Σ(c - w): this is
    the *longest path for the step-penalised weights w - c*, not the longest simple path of w
    the text names (on sparse 0/1 rewards it is the number of non-rewarding steps to the goal).
(b) `value_iteration_potential` / `emulating_rm_value_potential` — automated reward shaping for
    reward machines (Section 6.2.1, Algorithm 7): V* of the RM seen as a deterministic MDP whose
    actions are labels, Φ = -V*; for a CRA, on its emulating RM.
(c) `horizon_path_potential` — the quantity (a) claims, made well defined by the horizon: the
    largest Σ(w - κ) over paths of at most H - depth(v) steps from v into an accepting terminal
    (max-plus dynamic programming, one vectorised sweep per step).  It is exact for any weights,
    positive cycles included (where the longest simple path is NP-hard and (a) silently
    computes something else), respects the steps left in the episode, and with κ = c and
    enough steps it equals (a) — which is how the tests pin (a) down.  See docs/analysis.md.
(d) `rs_cra_longest_potential` — the reading of Section 6.3.1's text ("the length of the longest
    simple path" to a desirable terminal, Figure 6.3's caption) over Algorithm 8's *shifted*
    weights c - w ≥ 0: Φ = -ω·λ with λ the longest simple path.  Within the horizon the trap-state
    configuration graph has no cycles but self-loops (counters move one way per machine state on
    the shipped specs), which no simple path uses, so λ is exact by one reverse topological pass;
    a graph with another cycle is refused (the longest simple path is NP-hard there).

A `Potential` is defined on every configuration: terminal configurations get 0 (potential-based
shaping needs all terminals equal), a configuration outside the computed set (beyond the
horizon) gets the lowest potential of its machine state's computed configurations (the global
lowest if it has none), and a configuration from which the goal is unreachable (the trap, or
too few steps left) gets the lowest finite potential minus |ω|, below every way to succeed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cra_lang.analysis.config_graph import EdgeArrays, edge_arrays
from cra_lang.analysis.emulating_rm import DEFAULT_MAX_STATES, EmulatingRM, emulate
from cra_lang.analysis.trap_state import DEFAULT_PENALTY, trap_state_machine
from cra_lang.machine.configurations import ConfigurationIndex
from cra_lang.machine.machine import Machine


class NoGoal(ValueError):
    """No accepting terminal is reachable within the horizon: there is nothing to shape for."""


@dataclass(frozen=True, eq=False)
class Potential:
    """Φ over configurations of `machine`: `phi(states[N], counters[N, k]) -> float64[N]`."""

    name: str
    machine: Machine
    index: ConfigurationIndex | None  # None: one value per machine state (counter-free)
    values: np.ndarray  # per configuration id of `index` (or per state)
    fallback: np.ndarray  # per machine state, for configurations outside `index`

    def phi(self, states: np.ndarray, counters: np.ndarray | None = None) -> np.ndarray:
        states = np.asarray(states, dtype=np.int64).reshape(-1)
        if self.index is None:
            out = self.values[states].astype(np.float64)
        else:
            c = np.asarray(counters, dtype=np.int64).reshape(states.shape[0], -1)
            try:
                ids = self.index.lookup(states, c)
            except OverflowError:
                ids = np.full(states.shape[0], -1, dtype=np.int64)
            out = np.where(ids >= 0, self.values[np.maximum(ids, 0)], self.fallback[states])
        return np.where(self.machine.terminal[states], 0.0, out)

    def __call__(self, state: int, counters: tuple[int, ...] = ()) -> float:
        c = np.asarray(counters, dtype=np.int64).reshape(1, -1)
        return float(self.phi(np.array([state]), c)[0])

    def shaping(self, states, counters, next_states, next_counters, gamma: float) -> np.ndarray:
        """γΦ(next) - Φ(current), the shaping reward of potential-based shaping.

        The one shaping term of every learner (tabular QL/CQL/CRM, HCRA's policy over options,
        the deep +RS generators); `phi` is 0 on terminals, as potential-based shaping needs.
        """
        return gamma * self.phi(next_states, next_counters) - self.phi(states, counters)


def _finish(name: str, machine: Machine, index: ConfigurationIndex | None,
            states: np.ndarray, values: np.ndarray, unit: float = 1.0) -> Potential:
    """Fill unreachable-goal entries and per-state fallbacks; terminals are 0."""
    values = np.asarray(values, dtype=np.float64).copy()
    term = machine.terminal[states]
    finite = np.isfinite(values) & ~term
    lowest = float(values[finite].min()) if finite.any() else 0.0
    values[~np.isfinite(values)] = lowest - unit  # strictly below every way to succeed
    values[term] = 0.0
    per_state = np.full(machine.num_states, np.inf)
    np.minimum.at(per_state, states[finite], values[finite])
    fallback = np.where(np.isfinite(per_state), per_state, lowest)
    return Potential(name, machine, index, values, fallback)


def _goal_states(trap: Machine, trap_state: int) -> np.ndarray:
    """Per state of the trap-state CRA, whether a path may end there.

    A terminating task's paths end in an accepting terminal.  A continuing task has no goal
    state: its episodes end at the horizon wherever they are, so every state but the trap is a
    place to end (Φ is then the best return still to earn, and RS-CRA's distance is 0 off the
    trap: it only penalises the way into failure).
    """
    if not trap.continuing:
        return trap.accepting
    out = np.ones(trap.num_states, dtype=bool)
    out[trap_state] = False
    return out


def _trap_graph(machine: Machine, horizon: int, penalty: float, max_states: int
                ) -> tuple[EmulatingRM, EdgeArrays, np.ndarray]:
    trap = trap_state_machine(machine, penalty)
    rm = emulate(trap, horizon, max_states)
    goal = np.flatnonzero(_goal_states(trap, machine.num_states)[rm.states])
    if goal.size == 0:
        raise NoGoal(f"no accepting terminal of '{machine.name}' is reachable within "
                     f"{horizon} steps")
    return rm, edge_arrays(rm), goal


# ---------------------------------------------------------------------------- (a) RS-CRA
def rs_cra_potential(machine: Machine, horizon: int, penalty: float = DEFAULT_PENALTY,
                     omega: float = 1.0, max_states: int = DEFAULT_MAX_STATES) -> Potential:
    """Section 6.3.1 literally: negate, shift by |min|, Dijkstra to the goal, Φ = -ω·ℓ."""
    import networkx as nx

    rm, e, goal = _trap_graph(machine, horizon, penalty, max_states)
    neg = -e.weight
    shifted = neg + (abs(float(neg.min())) if neg.size else 0.0)
    g = nx.DiGraph()
    g.add_nodes_from(range(rm.num_states))
    # reversed edges: one multi-source run from the goal gives every vertex's distance to it
    g.add_weighted_edges_from(zip(e.target.tolist(), e.source.tolist(), shifted.tolist(),
                                  strict=True))
    dist = nx.multi_source_dijkstra_path_length(g, set(goal.tolist()))
    ell = np.full(rm.num_states, np.inf)
    ell[np.fromiter(dist.keys(), dtype=np.int64)] = np.fromiter(dist.values(), dtype=np.float64)
    return _finish("rs-cra", rm.cra, rm.index, rm.states, -omega * ell, abs(omega))


# ---------------------------------------------------------------------------- (d) longest path
class NotADag(ValueError):
    """The configuration graph has a cycle other than a self-loop: no exact longest path."""


def _in_edges(ptr: np.ndarray, frontier: np.ndarray) -> np.ndarray:
    """Edge positions (in target-sorted order) of every in-edge of `frontier`, no Python loop."""
    starts, counts = ptr[frontier], ptr[frontier + 1] - ptr[frontier]
    total = int(counts.sum())
    offsets = np.repeat(starts - (np.cumsum(counts) - counts), counts)
    return np.arange(total, dtype=np.int64) + offsets


def dag_longest_to(n: int, source: np.ndarray, target: np.ndarray, cost: np.ndarray,
                   goal: np.ndarray) -> np.ndarray:
    """λ(v) = max Σ cost over paths v -> goal (-inf where none), for a DAG without self-loops.

    Kahn's algorithm run backwards, one frontier at a time: a vertex joins the frontier once all
    its successors are final, then relaxes its in-edges with one `np.maximum.at`.  The Python
    loop is per topological level (about 2H on A^N B C^N), not per configuration.
    """
    order = np.argsort(target, kind="stable")
    src, dst, w = source[order], target[order], cost[order]
    ptr = np.searchsorted(dst, np.arange(n + 1))
    outdeg = np.bincount(src, minlength=n)
    best = np.full(n, -np.inf)
    best[goal] = 0.0
    frontier = np.flatnonzero(outdeg == 0)
    done = 0
    while frontier.size:
        done += frontier.size
        idx = _in_edges(ptr, frontier)
        if idx.size == 0:
            break
        np.maximum.at(best, src[idx], w[idx] + best[dst[idx]])
        outdeg -= np.bincount(src[idx], minlength=n)
        touched = np.unique(src[idx])
        frontier = touched[outdeg[touched] == 0]
    if done < n:
        raise NotADag(f"the configuration graph has a cycle through {n - done} configurations "
                      f"that is not a self-loop: the longest simple path is NP-hard there "
                      f"(use rs-cra or the horizon-bounded potential)")
    return best


def rs_cra_longest_potential(machine: Machine, horizon: int, penalty: float = DEFAULT_PENALTY,
                             omega: float = 1.0,
                             max_states: int = DEFAULT_MAX_STATES) -> Potential:
    """Φ = -ω·λ, λ the longest simple path to an accepting terminal over the shifted weights.

    Same graph and shift as `rs_cra_potential` (Algorithm 8's c - w with c = |min(-w)|), the
    longest instead of the shortest path.  Terminals get 0; the trap (only self-loops, so no
    path to the goal) gets the lowest finite potential - |ω|.
    """
    rm, e, goal = _trap_graph(machine, horizon, penalty, max_states)
    neg = -e.weight
    cost = neg + (abs(float(neg.min())) if neg.size else 0.0)
    keep = e.source != e.target  # a simple path never takes a self-loop
    lam = dag_longest_to(rm.num_states, e.source[keep], e.target[keep], cost[keep], goal)
    return _finish("rs-cra-longest", rm.cra, rm.index, rm.states, -omega * lam, abs(omega))


# ---------------------------------------------------------------------------- (c) horizon DP
def horizon_path_potential(machine: Machine, horizon: int, penalty: float = DEFAULT_PENALTY,
                           omega: float = 1.0, step_cost: float = 0.0,
                           steps: int | None = None,
                           max_states: int = DEFAULT_MAX_STATES) -> Potential:
    """Φ(v) = ω · max Σ(w - κ) over paths of ≤ T(v) steps from v into an accepting terminal.

    T(v) = H - depth(v) (the steps an episode can still take at v), or `steps` for all v.
    """
    rm, e, goal = _trap_graph(machine, horizon, penalty, max_states)
    n = rm.num_states
    budget = (np.full(n, steps, dtype=np.int64) if steps is not None
              else horizon - rm.depth)
    gain = e.weight - step_cost
    starts = np.flatnonzero(np.r_[True, e.source[1:] != e.source[:-1]]) if e.source.size \
        else np.zeros(0, dtype=np.int64)
    srcs = e.source[starts]
    best_len = np.full(n, -np.inf)
    best_len[goal] = 0.0
    out = np.where(budget <= 0, best_len, -np.inf)
    for t in range(1, int(budget.max(initial=0)) + 1):
        cand = gain + best_len[e.target]
        new = best_len.copy()
        if starts.size:
            new[srcs] = np.maximum(new[srcs], np.maximum.reduceat(cand, starts))
        at_t = budget == t
        out[at_t] = new[at_t]
        if np.array_equal(new, best_len):  # converged: longer budgets change nothing
            later = budget > t
            out[later] = new[later]
            break
        best_len = new
    return _finish("horizon-path", rm.cra, rm.index, rm.states, omega * out, abs(omega))


# ---------------------------------------------------------------------------- (b) Algorithm 7
def value_iteration(next_state: np.ndarray, reward: np.ndarray, terminal: np.ndarray,
                    gamma: float, tol: float = 1e-12, max_iter: int | None = None
                    ) -> np.ndarray:
    """Algorithm 7 over tables next_state[N, L], reward[N, L]; terminals keep V = 0.

    Jacobi sweeps (all states at once) rather than the in-place sweep of line 10: the same
    fixed point, reached without a Python loop per state.
    """
    n = next_state.shape[0]
    limit = max_iter if max_iter is not None else 100 * n + 10_000
    v = np.zeros(n, dtype=np.float64)
    live = ~terminal
    for _ in range(limit):
        new = np.where(live, (reward + gamma * v[next_state]).max(axis=1), 0.0)
        eps = float(np.abs(new - v).max(initial=0.0))
        v = new
        if eps <= tol:
            return v
    raise ValueError(f"value iteration did not converge in {limit} sweeps (γ = {gamma}: with "
                     f"γ = 1 a rewarding cycle makes V* infinite)")


def _constant_rewards(m: Machine) -> np.ndarray:
    if not m.is_constant:
        bad = next(r.text for r in m.rewards if not r.is_constant)
        raise ValueError(f"Algorithm 7 needs constant rewards (a simple reward machine); "
                         f"'{bad}' depends on features")
    return np.array([r.constant for r in m.rewards], dtype=np.float64)


def value_iteration_potential(rm: Machine, gamma: float = 0.9) -> Potential:
    """Φ(u) = -V*(u) for a counter-free machine (Section 6.2.1)."""
    if rm.num_counters:
        raise ValueError("Algorithm 7 is for reward machines (no counters); use "
                         "emulating_rm_value_potential for a CRA")
    const = _constant_rewards(rm)
    v = value_iteration(rm.next_state[:, :, 0], const[rm.reward_id[:, :, 0]], rm.terminal,
                        gamma)
    return Potential("value-iteration", rm, None, -v, np.zeros(rm.num_states))


def emulating_rm_value_potential(machine: Machine, horizon: int, gamma: float = 0.9,
                                 max_states: int = DEFAULT_MAX_STATES,
                                 rm: EmulatingRM | None = None) -> Potential:
    """Algorithm 7 on the emulating RM of a CRA: Φ(u, c) = -V*(<u, c>)."""
    rm = rm or emulate(machine, horizon, max_states)
    const = _constant_rewards(rm.cra)
    v = value_iteration(rm.next_state, const[rm.reward_id], rm.terminal, gamma)
    return _finish("emulating-rm-value-iteration", rm.cra, rm.index, rm.states, -v)
