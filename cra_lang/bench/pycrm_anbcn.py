"""specs/letterworld/anbcn.cra written as a pyrewardmachines 1.1.1 `CountingRewardMachine`.

This is the baseline the machine benchmark times our compiled tables against, so it must be
pycrm as its authors write it.  It follows the shape of the pycrm project's own LetterWorld CRM,
TristanBester/pycrm `examples/letter/machine.py` (commit 25c2a6a7) and
`examples/introduction/core/machine.py` (commit f0ab92d0): a `Symbol` enum, one
"WFF / (Z|NZ|-)" expression per edge in first-match order with the "/ (...)" catch-all last,
-1 for the terminal state, plain-number rewards (pycrm wraps them into reward functions) and
`sample_counter_configurations` returning `[(i,) for i in range(n)]`.

Its transitions are those of anbcn.cra (thesis Figure 4.2), which differs from the example in
three places, so that both machines give the same outcome on every trace:
  * u0 on B with n == 0, and u0 on C, go to the rejecting terminal (the example stays in u0 or
    goes to u1);
  * u1 on A or B with n != 0 rejects (the example stays in u1);
  * u1 with n == 0 on any label pays 1 and accepts (the thesis's τ-edge; the example pays on
    an extra C read with n == 0).
pycrm has one terminal state (F = [max state + 1]), so both `done` and `fail` map to it; the
reward (1 or 0) tells them apart.  This module imports pycrm at its top; cra_lang.bench.machine
imports it lazily.
"""

from __future__ import annotations

from enum import Enum, auto

from pycrm.automaton import CountingRewardMachine


class Symbol(Enum):
    """LetterWorld symbols, as in the pycrm example's label module."""

    A = auto()
    B = auto()
    C = auto()


class AnBCnCountingRewardMachine(CountingRewardMachine):
    """A^N B C^N (anbcn.cra) as a pycrm counting reward machine."""

    def __init__(self, num_counter_values: int = 6) -> None:
        # the example samples counters 0..5; the benchmark widens this for its large set
        self.num_counter_values = num_counter_values
        super().__init__(env_prop_enum=Symbol)

    @property
    def u_0(self) -> int:
        return 0

    @property
    def c_0(self) -> tuple[int, ...]:
        return (0,)

    def _get_state_transition_function(self) -> dict:
        return {
            0: {
                "A / (-)": 0,
                "B / (NZ)": 1,
                "B / (Z)": -1,
                "C / (-)": -1,
                "/ (-)": 0,
            },
            1: {
                "A / (NZ)": -1,
                "B / (NZ)": -1,
                "C / (NZ)": 1,
                "/ (Z)": -1,
                "/ (NZ)": 1,
            },
        }

    def _get_counter_transition_function(self) -> dict:
        return {
            0: {
                "A / (-)": (1,),
                "B / (NZ)": (0,),
                "B / (Z)": (0,),
                "C / (-)": (0,),
                "/ (-)": (0,),
            },
            1: {
                "A / (NZ)": (0,),
                "B / (NZ)": (0,),
                "C / (NZ)": (-1,),
                "/ (Z)": (0,),
                "/ (NZ)": (0,),
            },
        }

    def _get_reward_transition_function(self) -> dict:
        return {
            0: {
                "A / (-)": 0,
                "B / (NZ)": 0,
                "B / (Z)": 0,
                "C / (-)": 0,
                "/ (-)": 0,
            },
            1: {
                "A / (NZ)": 0,
                "B / (NZ)": 0,
                "C / (NZ)": 0,
                "/ (Z)": 1,
                "/ (NZ)": 0,
            },
        }

    def _get_possible_counter_configurations(self) -> list[tuple[int]]:
        return [(i,) for i in range(self.num_counter_values)]

    def sample_counter_configurations(self) -> list[tuple[int]]:
        return self._get_possible_counter_configurations()
