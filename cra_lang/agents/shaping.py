"""Glue between the learners and cra_lang.analysis: which machine to learn on, which potential.

CRM/HRM learn on the emulating reward machine (Theorem 5); +RS variants need a potential: RS-CRA
(Section 6.3, trap-state CRA + longest-path potentials) for CQL/HCRA and automated shaping
(Algorithm 7, value iteration on the RM) for QL/CRM/HRM.  Both come from the analysis package;
this module only adapts them and says clearly when they are missing.
"""

from __future__ import annotations

import importlib
from typing import Any

from cra_lang.machine import Machine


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
    mod = _analysis("emulating")
    return mod.emulating_rm(machine, horizon)


def potential(kind: str, machine: Machine, gamma: float, omega: float,
              trap_penalty: float) -> tuple[Machine, Any]:
    """(machine to learn on, potential with a vectorised `phi(states, counters)`)."""
    if kind == "automated":
        mod = _analysis("potentials")
        return machine, mod.automated_potential(machine, gamma)
    if kind == "rs-cra":
        mod = _analysis("potentials")
        trap = mod.trap_state_machine(machine, penalty=trap_penalty)
        return trap, mod.rs_cra_potential(trap, omega=omega)
    raise ValueError(f"unknown shaping {kind!r}")
