"""Complexity of a CRA and of its emulating RM (Theorems 6-7, Figures 4.6-4.7).

Three measures: sizes as the thesis counts them (states; transitions |U|·2^k·|Σ|, resp.
|U^r|·|Σ| for the RM) next to the rules actually written; McCabe's M = E - N + 2P of the
automaton graph (one edge per written rule, P weakly connected components); and radon's
cyclomatic complexity of the code that implements the automaton (`cra_lang.emit.python`),
which is Figure 4.7's measure.  networkx and radon are imported only when used.
"""

from __future__ import annotations

from dataclasses import dataclass

from cra_lang.analysis.emulating_rm import EmulatingRM, cra_transitions
from cra_lang.machine.machine import Machine

MAX_CODE_RULES = 200_000  # above this, emitting and measuring the RM's code is skipped


@dataclass(frozen=True)
class Complexity:
    states: int
    transitions: int  # the thesis's count (domain of δ_u)
    rules: int  # rules written
    edges: int  # distinct (source, target) pairs of the rules
    mccabe: int  # E - N + 2P, E = rules
    cyclomatic: int | None  # radon, of the emitted Python; None when too large to emit

    def to_json(self) -> dict[str, int | None]:
        return dict(self.__dict__)


def mccabe(n_nodes: int, edges: list[tuple[int, int]] | None, components: int | None = None,
           n_edges: int | None = None) -> int:
    """M = E - N + 2P; P from networkx unless given (a reachable set is one component)."""
    if components is None:
        import networkx as nx

        g = nx.MultiDiGraph()
        g.add_nodes_from(range(n_nodes))
        g.add_edges_from(edges or [])
        components = nx.number_weakly_connected_components(g)
    e = len(edges) if n_edges is None else n_edges
    return e - n_nodes + 2 * components


def code_cyclomatic(source: str) -> int:
    """Total radon cyclomatic complexity of the functions in `source`."""
    from radon.complexity import cc_visit

    return int(sum(block.complexity for block in cc_visit(source)))


def cra_complexity(m: Machine, code: bool = True) -> Complexity:
    from cra_lang.emit.python import machine_to_python

    edges = [(r.source, r.target) for r in m.rules]
    return Complexity(
        states=m.num_states,
        transitions=cra_transitions(m),
        rules=len(m.rules),
        edges=len(set(edges)),
        mccabe=mccabe(m.num_states, edges),
        cyclomatic=code_cyclomatic(machine_to_python(m)) if code else None,
    )


def rm_complexity(rm: EmulatingRM, code: bool = True,
                  max_code_rules: int = MAX_CODE_RULES) -> Complexity:
    """Every RM state is reachable from the initial one, so the graph has P = 1."""
    from cra_lang.emit.python import machine_to_python

    n_rules = rm.num_rules
    cyc = None
    if code and n_rules <= max_code_rules:
        cyc = code_cyclomatic(machine_to_python(rm.machine(rules=True)))
    return Complexity(
        states=rm.num_states,
        transitions=rm.num_transitions,
        rules=n_rules,
        edges=rm.num_edges,
        mccabe=mccabe(rm.num_states, None, components=1, n_edges=n_rules),
        cyclomatic=cyc,
    )
