"""Glue between the learners and cra_lang.analysis: which machine to learn on, which potential.

CRM/HRM learn on the emulating reward machine (Theorem 5); +RS variants need a potential: RS-CRA
(Section 6.3, trap-state CRA + longest-path potentials) for CQL/HCRA and the deep +RS variants,
automated shaping (Algorithm 7, value iteration on the RM) for QL/CRM/HRM.  Every learner shapes
with the one `Potential.shaping` of `cra_lang.analysis.potentials`.
"""

from __future__ import annotations

from cra_lang.analysis.emulating_rm import TooLarge, emulate
from cra_lang.analysis.potentials import (
    Potential,
    emulating_rm_value_potential,
    rs_cra_longest_potential,
    rs_cra_potential,
    value_iteration_potential,
)
from cra_lang.analysis.trap_state import trap_state_machine
from cra_lang.machine.machine import Machine

# The two readings of RS-CRA's potential (Section 6.3.1), by the shaping name a variant names.
RS_CRA_POTENTIALS = {"rs-cra": rs_cra_potential, "rs-cra-longest": rs_cra_longest_potential}


class MissingAnalysis(RuntimeError):
    """Raised when an algorithm needs an analysis that cannot be built (too large)."""


def emulating_machine(machine: Machine, horizon: int | None) -> Machine:
    """The emulating reward machine of `machine` (itself when it has no counters)."""
    if machine.num_counters == 0:
        return machine
    if horizon is None:
        raise ValueError(f"machine {machine.name!r} declares no horizon, which its emulating "
                         f"reward machine needs (set rm_horizon)")
    try:
        return emulate(machine, int(horizon)).machine()
    except TooLarge as err:
        raise MissingAnalysis(f"the emulating reward machine of {machine.name!r} is too large "
                              f"({err}); set a smaller rm_horizon") from None


def potential(kind: str, machine: Machine, gamma: float, omega: float,
              trap_penalty: float, horizon: int | None) -> tuple[Machine, Potential]:
    """(machine to learn on, potential with a vectorised `phi(states, counters)`).

    "automated": Algorithm 7 (Φ = -V*) on the machine if it has no counters, else on its
    emulating RM.  "rs-cra": learn on the trap-state CRA (Definition 4), whose failing
    transitions lead to a non-terminal trap, with the RS-CRA potential (Section 6.3.1).
    "rs-cra-longest": the same trap-state CRA, Φ = -ω · the longest simple path to the goal over
    Algorithm 8's shifted weights (the text's reading of Section 6.3.1; docs/analysis.md).
    """
    if kind == "automated":
        if machine.num_counters == 0:
            return machine, value_iteration_potential(machine, gamma)
        return machine, emulating_rm_value_potential(machine, _horizon(machine, horizon), gamma)
    if kind in RS_CRA_POTENTIALS:
        trap = trap_state_machine(machine, trap_penalty)
        pot = RS_CRA_POTENTIALS[kind](machine, _horizon(machine, horizon), trap_penalty, omega)
        return trap, pot
    raise ValueError(f"unknown shaping {kind!r}")


def learning_machine(task: Machine, emulating: bool, shaping: str | None, gamma: float,
                     omega: float, trap_penalty: float,
                     horizon: int | None) -> tuple[Machine, Potential | None]:
    """The machine a tabular variant learns on and its potential: the task or its emulating RM
    (CRM/HRM), then, for +RS, the shaping's machine and potential."""
    machine = emulating_machine(task, horizon) if emulating else task
    if shaping is None:
        return machine, None
    return potential(shaping, machine, gamma, omega, trap_penalty, horizon)


def _horizon(machine: Machine, horizon: int | None) -> int:
    h = horizon or machine.horizon
    if h is None:
        raise ValueError(f"machine {machine.name!r} declares no horizon, which shaping "
                         f"potentials need (declare one, or set rm_horizon)")
    return int(h)
