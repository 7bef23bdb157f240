"""The compiled machine's tables as the JSON the page's stepper reads.

The page steps these tables exactly as `Machine.step` does (a cell is
(state · |Σ| + label) · 2^k + Z(c), Z(c) bit i set when counter i is non-zero), so what the
page shows after a trace is what `cra simulate` prints for it; nothing of the spec's text is
evaluated.  Rewards are their constant, or null for a term over features, which the page shows
as the term's text (a label trace has no features).
"""

from __future__ import annotations

from typing import Any

from cra_lang.machine.machine import Machine

MAX_CELLS = 2_000_000
"""Cells the page may carry (four integer tables of this many entries are ~30 MB of JSON)."""


class TooLargeToStep(ValueError):
    """The machine's tables are too large to embed in a page."""


def tables(m: Machine, edge_of_rule: list[int]) -> dict[str, Any]:
    """The JSON-able stepping data of `m`; `edge_of_rule[i]` is the drawing's edge of rule i."""
    n_cells = int(m.next_state.size)
    if n_cells > MAX_CELLS:
        raise TooLargeToStep(f"'{m.name}' has {n_cells:,} table cells; a page steps at most "
                             f"{MAX_CELLS:,}")
    n_states, n_labels, n_pats = m.next_state.shape
    return {
        "name": m.name,
        "states": list(m.states),
        "kinds": list(m.kinds),
        "start": m.start,
        "counters": list(m.counters),
        "initial": [int(c) for c in m.initial_counters],
        "propositions": list(m.propositions),
        "exclusive": bool(m.alphabet.exclusive),
        "labels": [m.alphabet.format(i) for i in range(n_labels)],
        "shape": [int(n_states), int(n_labels), int(n_pats)],
        "next": m.next_state.reshape(-1).tolist(),
        "delta": m.delta.reshape(-1).tolist(),
        "reward": m.reward_id.reshape(-1).tolist(),
        "rule": m.rule_id.reshape(-1).tolist(),
        "rewards": [{"text": r.text, "value": r.constant if r.is_constant else None}
                    for r in m.rewards],
        "rules": [{"source": r.source, "target": r.target, "edge": edge_of_rule[i],
                   "line": r.line} for i, r in enumerate(m.rules)],
        "continuing": bool(m.continuing),
        "success_return": m.success_return,
    }
