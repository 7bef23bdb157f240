"""The trap-state CRA (Bester 2024, Definition 4).

Potential-based shaping gives every terminal the same potential, so a failing terminal would
look as good as success.  The trap-state CRA removes the failing terminals from play: each
transition into a *rejecting* terminal (the thesis's footnote: "transitions resulting in task
failure"; its W literally lists all transitions into F, which would also trap success) goes
instead to one non-terminal trap state, with the transition's own reward and no counter update
(δ'_c = 0); the trap loops forever on every label with the constant penalty p.  The rejecting
states stay in the machine (F' = F, so state indices do not move) but become unreachable; the
exported spec (`trap_state_spec`) leaves them out, since declaring a state nothing reaches is
what `cra check` warns about.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from cra_lang.analysis.emulating_rm import const_reward
from cra_lang.machine.machine import KIND_NORMAL, Machine, Rule

DEFAULT_PENALTY = -1.0  # Figure 6.4 uses p = -1


def trap_state_machine(m: Machine, penalty: float = DEFAULT_PENALTY,
                       name: str = "trap") -> Machine:
    """The trap-state CRA of `m` with penalty `penalty` per step in the trap."""
    while name in m.states:
        name += "_"
    u, n_l, n_z = m.next_state.shape
    k = m.num_counters
    trap = u
    rewards = (*m.rewards, const_reward(penalty))
    p_id = len(rewards) - 1
    into_fail = m.rejecting[m.next_state] & ~m.terminal[:, None, None]

    next_state = np.concatenate([m.next_state, np.full((1, n_l, n_z), trap, dtype=np.int64)])
    next_state[:u][into_fail] = trap
    delta = np.concatenate([m.delta, np.zeros((1, n_l, n_z, k), dtype=np.int64)])
    delta[:u][into_fail] = 0
    reward_id = np.concatenate([m.reward_id, np.full((1, n_l, n_z), p_id, dtype=np.int64)])
    rules = [Rule(r.source, trap, r.guard, (), r.reward, r.line) if m.rejecting[r.target]
             else r for r in m.rules]
    rules.append(Rule(trap, trap, "true", (), p_id))
    rule_id = np.concatenate([m.rule_id, np.full((1, n_l, n_z), len(rules) - 1,
                                                 dtype=np.int64)])
    return Machine(
        name=f"{m.name}_trap",
        alphabet=m.alphabet,
        counters=m.counters,
        initial_counters=m.initial_counters,
        states=(*tuple(m.states), name),
        kinds=(*tuple(m.kinds), KIND_NORMAL),
        start=m.start,
        next_state=next_state,
        delta=delta,
        reward_id=reward_id,
        rule_id=rule_id,
        rewards=rewards,
        rules=tuple(rules),
        horizon=m.horizon,
        features=m.features,
        continuing=m.continuing,
        success_return=m.success_return,
    )


def trap_state_spec(m: Machine, penalty: float = DEFAULT_PENALTY) -> str:
    """The trap-state CRA of `m` as `.cra` text that checks without a warning `m`'s own spec
    does not have: the rejecting states nothing reaches any more, and the trap itself when
    nothing in `m` fails, are not declared (the header says which)."""
    from cra_lang.emit.spec import EXPORT, machine_to_ir
    from cra_lang.lang.printer import format_spec

    t = trap_state_machine(m, penalty)
    trap = t.states[-1]
    spec = machine_to_ir(t)
    succ: dict[str, set[str]] = {}
    for tr in spec.transitions:
        succ.setdefault(tr.source, set()).add(tr.target)
    reached, stack = {spec.start}, [spec.start]
    while stack:
        for v in succ.get(stack.pop(), ()):
            if v not in reached:
                reached.add(v)
                stack.append(v)
    dropped = [s.name for s in spec.states if s.name not in reached
               and (s.kind == "reject" or s.name == trap)]
    spec = replace(spec, states=tuple(s for s in spec.states if s.name not in dropped),
                   transitions=tuple(tr for tr in spec.transitions if tr.source not in dropped))
    header = f"Trap-state CRA of '{m.name}' (Bester 2024, Definition 4), penalty {penalty:g} " \
             f"per step in the trap."
    failing = [n for n in dropped if n != trap]
    if failing:
        header += (f"\nIts rejecting state(s) {', '.join(failing)} are left out: every "
                   f"transition into them goes to the trap.")
    if trap in dropped:
        header += f"\nNothing in '{m.name}' fails, so the trap state is left out too."
    return format_spec(spec, header, layout=EXPORT)
