"""Options between machine nodes and the option reward, for HCRA and HRM (tabular and deep).

An option τ = (source node -> target node) runs from a node until the node changes (Section 5.2,
Algorithms 5 and 6).  A node is a configuration <u, c> (HCRA) or a machine state u (HRM on the
machine's states); self-loops are not options: they never terminate.  The option reward is
r_τ = r + r⁺ when the node changes to the option's target, r + r⁻ when it changes to any other
node, and r while it stays.  `Options` stores every option of every node as flat arrays, each
node's options contiguous, so that learners update and expand them in batches.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from cra_lang.machine.machine import Machine


class Options:
    """Option i goes from node `src[i]` to node `dst[i]`; node n owns `start[n]` + 0..count[n]-1.

    Nodes are added in any order (a tabular learner expands configurations as it meets them);
    each `add` appends the options of new nodes.
    """

    def __init__(self, n_nodes: int = 0):
        self.src = np.empty(0, dtype=np.int64)
        self.dst = np.empty(0, dtype=np.int64)
        self.start = np.zeros(n_nodes, dtype=np.int64)
        self.count = np.zeros(n_nodes, dtype=np.int64)

    def __len__(self) -> int:
        return int(self.src.shape[0])

    def grow(self, n_nodes: int) -> None:
        """Make nodes 0..n_nodes-1 exist (new ones own no options yet)."""
        extra = n_nodes - self.start.shape[0]
        if extra > 0:
            self.start = np.concatenate([self.start, np.zeros(extra, dtype=np.int64)])
            self.count = np.concatenate([self.count, np.zeros(extra, dtype=np.int64)])

    def add(self, src: np.ndarray, dst: np.ndarray) -> None:
        """Append the options (src[i] -> dst[i]) of nodes that own none yet; sorted by src."""
        src, dst = np.asarray(src, dtype=np.int64), np.asarray(dst, dtype=np.int64)
        if src.size == 0:
            return
        self.grow(int(max(src.max(), dst.max())) + 1)
        nodes, first, cnt = np.unique(src, return_index=True, return_counts=True)
        self.start[nodes] = len(self) + first
        self.count[nodes] = cnt
        self.src = np.concatenate([self.src, src])
        self.dst = np.concatenate([self.dst, dst])

    def span(self, node: int) -> slice:
        """The option ids of `node`, as a slice (a view into per-option tables)."""
        s = int(self.start[node])
        return slice(s, s + int(self.count[node]))

    def of(self, node: int) -> np.ndarray:
        """The option ids of `node`."""
        s = int(self.start[node])
        return np.arange(s, s + int(self.count[node]), dtype=np.int64)

    @property
    def max_slots(self) -> int:
        """The most options any node owns (at least 1)."""
        return int(max(1, self.count.max(initial=0)))

    def option(self, node: int, slot: int) -> int:
        """The node's (slot mod count)-th option, or -1 when it owns none."""
        n = int(self.count[node])
        return int(self.start[node] + slot % n) if n else -1

    def expand(self, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(row of `nodes` each option belongs to, option id) over all options of `nodes`.

        A node of -1 (outside the set) owns no options.
        """
        nodes = np.asarray(nodes)
        cnt = np.where(nodes >= 0, self.count[np.maximum(nodes, 0)], 0)
        rows = np.repeat(np.arange(nodes.size), cnt)
        offs = np.arange(rows.size) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        return rows, self.start[nodes[rows]] + offs


def configuration_options(machine: Machine, states: np.ndarray, counters: np.ndarray,
                          ids: np.ndarray, ids_of: Callable[[np.ndarray, np.ndarray], np.ndarray],
                          reject_options: bool = True
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The options of configurations `ids` (rows `states`, `counters`): one per successor.

    Every configuration is stepped on every label in one `Machine.table_step`; `ids_of` maps
    successors to node ids (a growing set adds them, in row order).  Returns (source ids,
    target ids, target states, target counters), sorted by source then target; terminal
    sources, self-loops and successors outside the set (-1) own no option, nor (unless
    `reject_options`) rejecting successors.
    """
    states = np.asarray(states, dtype=np.int64)
    counters = np.asarray(counters, dtype=np.int64).reshape(states.shape[0], -1)
    ids = np.asarray(ids, dtype=np.int64)
    n_l = machine.num_labels
    rep = np.repeat(np.arange(ids.size), n_l)
    ns, nc, _ = machine.table_step(states[rep], counters[rep], np.tile(np.arange(n_l), ids.size))
    dst, src = ids_of(ns, nc), ids[rep]
    keep = (dst != src) & (dst >= 0) & ~machine.terminal[states[rep]]
    if not reject_options:
        keep &= ~machine.rejecting[ns]
    pairs, first = np.unique(np.stack([src[keep], dst[keep]], 1), axis=0, return_index=True)
    return pairs[:, 0], pairs[:, 1], ns[keep][first], nc[keep][first]


def state_options(machine: Machine, reject_options: bool = True
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The options between machine states (HRM): (source states, target states), sorted.

    A state's targets are its successors under any label and any zero pattern of the counters:
    the machine's transition graph, read from `next_state` (no configuration is stepped).
    Unless `reject_options`, rejecting targets own no option.
    """
    n_cells = machine.num_labels * machine.next_state.shape[2]
    src = np.repeat(np.arange(machine.num_states), n_cells)
    dst = machine.next_state.reshape(-1)
    keep = (dst != src) & ~machine.terminal[src]
    if not reject_options:
        keep &= ~machine.rejecting[dst]
    pairs = np.unique(np.stack([src[keep], dst[keep]], 1), axis=0)
    return pairs[:, 0], pairs[:, 1]


def option_reward(rewards: np.ndarray, src: np.ndarray, nxt: np.ndarray, dst: np.ndarray,
                  r_plus: float, r_minus: float) -> tuple[np.ndarray, np.ndarray]:
    """(r_τ, ended) of options with source node `src` and target `dst` whose node became `nxt`.

    `rewards` is the base reward of each row; an option ends when its node changes.
    """
    ended = nxt != src
    return rewards + np.where(ended, np.where(nxt == dst, r_plus, r_minus), 0.0), ended


__all__ = ["Options", "configuration_options", "option_reward", "state_options"]
