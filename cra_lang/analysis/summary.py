"""The numbers `cra analyze` and `cra report` print for one spec and one horizon.

Γ, the exact reachable set, the CRA's and the emulating RM's complexity, the thesis's closed
forms (Theorems 6-7) and whether they hold.  When more than `max_states` configurations are
reachable the RM is not materialised and only analytic counts are reported.

`max_states` bounds the work done before that decision, not only its outcome: when the closed
form bound on reachable configurations fits it, the search runs in full; otherwise the search
is also cut at `max_states // LAYERS_PER_STATE` breadth-first layers (a layer costs a fixed
overhead however few configurations it adds), so a horizon of 10^9 is answered at once.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from cra_lang.analysis.complexity import cra_complexity, rm_complexity
from cra_lang.analysis.emulating_rm import (
    DEFAULT_MAX_STATES,
    EmulatingRM,
    cra_transitions,
    materialise,
    states_formula,
    transitions_formula,
)
from cra_lang.machine.configurations import gamma_bound, reachable, reachable_bound
from cra_lang.machine.machine import Machine

LAYERS_PER_STATE = 2000  # the default --max-states of 2,000,000 allows 1,000 layers
MIN_LAYERS = 1000  # enough for the shipped specs' horizons and for sets that saturate early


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
    if not m.continuing and (not m.accepting.any() or not accepting_reachable(m)):
        raise AnalysisError(f"'{m.name}' has no reachable accepting terminal: there is no task "
                            f"to complete (declare `accept` states and transitions into them)")
    for r in m.rewards:
        if not (np.isfinite(r.low) and np.isfinite(r.high)):
            raise AnalysisError(f"reward '{r.text}' has no finite bounds over the declared "
                                f"feature ranges; Definition 5 needs its minimum")
    return gamma


def layer_budget(max_states: int) -> int:
    """Breadth-first layers searched when the closed form does not rule out `max_states`."""
    return max(MIN_LAYERS, max_states // LAYERS_PER_STATE)


def bounded_emulate(m: Machine, horizon: int, max_states: int,
                    progress: Callable[[int, int], None] | None = None,
                    ) -> tuple[EmulatingRM | None, int, str | None]:
    """The emulating RM if it fits `max_states`, the closed-form bound, and why not if not.

    The decision is made from `reachable_bound` before searching; past it the search is
    bounded in configurations and in layers, so the work is O(max_states) either way.
    """
    bound = reachable_bound(m, horizon)
    layers = None if bound <= max_states else layer_budget(max_states)
    reach = reachable(m, horizon, max_configs=max_states, max_layers=layers,
                      progress=progress)
    if reach.complete and len(reach) <= max_states:
        return materialise(m, horizon, reach), bound, None
    if len(reach) > max_states:
        why = f"more than {max_states:,} configurations are reachable within {horizon} steps"
    else:
        why = (f"up to {bound:,} configurations may be reachable (closed form), more than "
               f"--max-states {max_states:,}, and the search stopped at depth {layers:,} of "
               f"{horizon:,} with {len(reach):,} found")
    return None, bound, why


def analyze(m: Machine, horizon: int, max_states: int = DEFAULT_MAX_STATES,
            code: bool = True, progress: Callable[[int, int], None] | None = None,
            ) -> tuple[dict[str, Any], EmulatingRM | None]:
    gamma = validate(m, horizon)
    rm, bound, why = bounded_emulate(m, horizon, max_states, progress)
    cra = cra_complexity(m, code=code).to_json()
    s_formula, t_formula = states_formula(m, horizon), transitions_formula(m, horizon)
    out: dict[str, Any] = {
        "spec": m.name,
        "horizon": horizon,
        "gamma_bound": gamma,
        "continuing": m.continuing,
        "reachable_configurations": rm.num_states if rm is not None else None,
        "cra": cra,
        "emulating_rm": {
            "materialised": rm is not None,
            "max_states": max_states,
            "configurations_bound": bound,
            "not_materialised_reason": why,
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
