"""The numbers `cra analyze` and `cra report` print for one spec and one horizon.

Γ, the exact reachable set, the CRA's and the emulating RM's complexity, the thesis's closed
forms (Theorems 6-7) and whether they hold.  When more than `max_states` configurations are
reachable the RM is not materialised and only analytic counts are reported.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cra_lang.analysis.complexity import cra_complexity, rm_complexity
from cra_lang.analysis.emulating_rm import (
    DEFAULT_MAX_STATES,
    EmulatingRM,
    TooLarge,
    cra_transitions,
    emulate,
    states_formula,
    transitions_formula,
)
from cra_lang.machine.configurations import gamma_bound
from cra_lang.machine.machine import Machine


class AnalysisError(ValueError):
    """Input the analysis cannot use (bad horizon, no reachable goal, unbounded reward)."""


def accepting_reachable(m: Machine) -> bool:
    """Whether some accepting state is reachable in the counter-free abstraction (any Z)."""
    seen = np.zeros(m.num_states, dtype=bool)
    seen[m.start] = True
    frontier = np.array([m.start])
    while frontier.size:
        nxt = np.unique(m.next_state[frontier].reshape(-1))
        nxt = nxt[~seen[nxt]]
        seen[nxt] = True
        frontier = nxt[~m.terminal[nxt]]
    return bool(seen[m.accepting].any())


def validate(m: Machine, horizon: int) -> int:
    """Γ for the horizon, or AnalysisError with a one-line reason."""
    try:
        gamma = gamma_bound(m, horizon)
    except ValueError as err:
        raise AnalysisError(str(err)) from None
    if not m.accepting.any() or not accepting_reachable(m):
        raise AnalysisError(f"'{m.name}' has no reachable accepting terminal: there is no task "
                            f"to complete (declare `accept` states and transitions into them)")
    for r in m.rewards:
        if not (np.isfinite(r.low) and np.isfinite(r.high)):
            raise AnalysisError(f"reward '{r.text}' has no finite bounds over the declared "
                                f"feature ranges; Definition 5 needs its minimum")
    return gamma


def analyze(m: Machine, horizon: int, max_states: int = DEFAULT_MAX_STATES,
            code: bool = True) -> tuple[dict[str, Any], EmulatingRM | None]:
    gamma = validate(m, horizon)
    try:
        rm = emulate(m, horizon, max_states)
    except TooLarge:
        rm = None
    cra = cra_complexity(m, code=code).to_json()
    s_formula, t_formula = states_formula(m, horizon), transitions_formula(m, horizon)
    out: dict[str, Any] = {
        "spec": m.name,
        "horizon": horizon,
        "gamma_bound": gamma,
        "reachable_configurations": rm.num_states if rm is not None else None,
        "cra": cra,
        "emulating_rm": {
            "materialised": rm is not None,
            "max_states": max_states,
            "states_formula": s_formula,
            "transitions_formula": t_formula,
        },
        "theorems": {
            "6_states_formula_gt_cra": s_formula > m.num_states if m.num_counters
            else s_formula == m.num_states,
            "7_transitions_formula_ge_cra": t_formula >= cra_transitions(m),
        },
    }
    if rm is not None:
        out["emulating_rm"].update(rm_complexity(rm, code=code).to_json())
        out["emulating_rm"]["cut_transitions"] = int(rm.cut.sum())
        goal = bool(m.accepting[rm.states].any())
        out["accepting_reachable_within_horizon"] = goal
        out["theorems"]["materialised_states_le_formula"] = rm.num_states <= s_formula
    else:
        out["emulating_rm"].update({"states": None, "transitions": None, "rules": None,
                                    "edges": None, "mccabe": None, "cyclomatic": None})
    return out, rm
