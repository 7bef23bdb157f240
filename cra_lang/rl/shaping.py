"""Glue between the learners and cra_lang.analysis: which machine to learn on, which potential.

CRM/HRM learn on the emulating reward machine (Theorem 5); +RS variants need a potential: RS-CRA
(Section 6.3, trap-state CRA + longest-path potentials) for CQL/HCRA and automated shaping
(Algorithm 7, value iteration on the RM) for QL/CRM/HRM.  Both come from the analysis package;
this module only adapts them and says clearly when they are missing.
"""

from __future__ import annotations

import importlib
from typing import Any

from cra_lang.machine.machine import Machine


class MissingAnalysis(RuntimeError):
    """Raised when an algorithm needs a cra_lang.analysis piece this checkout lacks."""


def _analysis(module: str) -> Any:
    try:
        return importlib.import_module(f"cra_lang.analysis.{module}")
    except ModuleNotFoundError as err:
        raise MissingAnalysis(f"this algorithm needs cra_lang.analysis.{module}, which is not "
                              f"available in this checkout") from err


def emulating_machine(machine: Machine, horizon: int | None) -> Machine:
    """The emulating reward machine of `machine` (itself when it has no counters)."""
    if machine.num_counters == 0:
        return machine
    mod = _analysis("emulating_rm")
    if horizon is None:
        raise ValueError(f"machine {machine.name!r} declares no horizon, which its emulating "
                         f"reward machine needs (set rm_horizon)")
    try:
        return mod.emulate(machine, int(horizon)).machine()
    except mod.TooLarge as err:
        raise MissingAnalysis(f"the emulating reward machine of {machine.name!r} is too large "
                              f"({err}); set a smaller rm_horizon") from None


def potential(kind: str, machine: Machine, gamma: float, omega: float,
              trap_penalty: float, horizon: int | None) -> tuple[Machine, Any]:
    """(machine to learn on, potential with a vectorised `phi(states, counters)`).

    "automated": Algorithm 7 (Φ = -V*) on the machine if it has no counters, else on its
    emulating RM.  "rs-cra": learn on the trap-state CRA (Definition 4), whose failing
    transitions lead to a non-terminal trap, with the RS-CRA potential (Section 6.3.1).
    """
    mod = _analysis("potentials")
    if kind == "automated":
        if machine.num_counters == 0:
            return machine, mod.value_iteration_potential(machine, gamma)
        return machine, mod.emulating_rm_value_potential(machine, _horizon(machine, horizon),
                                                         gamma)
    if kind == "rs-cra":
        trap = _analysis("trap_state").trap_state_machine(machine, trap_penalty)
        pot = mod.rs_cra_potential(machine, _horizon(machine, horizon), trap_penalty, omega)
        return trap, pot
    raise ValueError(f"unknown shaping {kind!r}")


def _horizon(machine: Machine, horizon: int | None) -> int:
    h = horizon or machine.horizon
    if h is None:
        raise ValueError(f"machine {machine.name!r} declares no horizon, which shaping "
                         f"potentials need (set rm_horizon)")
    return int(h)
