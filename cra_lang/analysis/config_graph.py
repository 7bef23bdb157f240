"""The graph representation of a CRA (Bester 2024, Definition 5) over reachable configurations.

Vertices are the configurations reachable within the horizon (the emulating RM's states, not
all of U × {0..Γ}^k); there is an edge v_i -> v_j when some label takes v_i to v_j, weighted by
the minimum of that transition's reward function (`Reward.low`, the bound over the declared
feature ranges), the minimum over labels when several labels give the same edge.  Terminal
configurations have no out-edges, and the horizon's cut self-loops (see `emulating_rm`) are left
out, since they are not transitions of the CRA.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cra_lang.analysis.emulating_rm import EmulatingRM


@dataclass(frozen=True)
class EdgeArrays:
    """Definition 5's edges as arrays, sorted by (source, target), one row per edge."""

    source: np.ndarray
    target: np.ndarray
    weight: np.ndarray  # min reward bound over the labels of the edge
    high: np.ndarray  # max reward bound over the labels of the edge


def edge_arrays(rm: EmulatingRM) -> EdgeArrays:
    n_l = rm.cra.num_labels
    live = np.flatnonzero(~rm.terminal)
    src = np.repeat(live, n_l)
    dst = rm.next_state[live].reshape(-1)
    rid = rm.reward_id[live].reshape(-1)
    keep = ~rm.cut[live].reshape(-1)
    src, dst, rid = src[keep], dst[keep], rid[keep]
    low = np.array([r.low for r in rm.cra.rewards], dtype=np.float64)[rid]
    high = np.array([r.high for r in rm.cra.rewards], dtype=np.float64)[rid]
    key = src * max(rm.num_states, 1) + dst
    order = np.lexsort((low, key))
    key, low, high = key[order], low[order], high[order]
    first = np.ones(key.shape[0], dtype=bool)
    first[1:] = key[1:] != key[:-1]
    starts = np.flatnonzero(first)
    w = low[starts]  # sorted by low within each key: the first is the minimum
    h = np.maximum.reduceat(high, starts) if starts.size else high[:0]
    return EdgeArrays(src[order][starts], dst[order][starts], w, h)


def configuration_graph(rm: EmulatingRM):
    """A networkx DiGraph: nodes are RM state ids with `name`, `state`, `counters`, `kind`."""
    import networkx as nx

    e = edge_arrays(rm)
    g = nx.DiGraph(name=f"{rm.cra.name} configurations, H={rm.horizon}")
    names = rm.names()
    kinds = rm.kinds()
    for i in range(rm.num_states):
        g.add_node(i, name=names[i], state=rm.cra.states[int(rm.states[i])],
                   counters=",".join(str(int(c)) for c in rm.counters[i]), kind=kinds[i])
    g.add_weighted_edges_from(zip(e.source.tolist(), e.target.tolist(), e.weight.tolist(),
                                  strict=True))
    return g


def graph_to_dot(rm: EmulatingRM) -> str:
    e = edge_arrays(rm)
    names = rm.names()
    kinds = rm.kinds()
    style = {"accept": ' shape=doublecircle style=filled fillcolor="#c8f7c5"',
             "reject": ' shape=doubleoctagon style=filled fillcolor="#f7c5c5"', "normal": ""}
    out = [f'digraph "{rm.cra.name}_configurations_h{rm.horizon}" {{', "  rankdir=LR;"]
    for i in range(rm.num_states):
        out.append(f'  {i} [label="{names[i]}"{style[kinds[i]]}];')
    for s, d, w in zip(e.source.tolist(), e.target.tolist(), e.weight.tolist(), strict=True):
        out.append(f'  {s} -> {d} [label="{w:g}"];')
    out.append("}")
    return "\n".join(out) + "\n"


def write_graph(rm: EmulatingRM, path: str) -> None:
    """DOT for `.dot`, GraphML (networkx) for `.graphml`."""
    if path.endswith(".graphml"):
        import networkx as nx

        nx.write_graphml(configuration_graph(rm), path)
    elif path.endswith(".dot"):
        with open(path, "w", encoding="utf-8") as f:
            f.write(graph_to_dot(rm))
    else:
        raise ValueError(f"graph output {path!r}: use a .dot or .graphml file name")
