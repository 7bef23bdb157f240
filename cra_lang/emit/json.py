"""Machine -> a JSON-able dict: the contract `cra compile --emit json` prints for other tools."""

from __future__ import annotations

from typing import Any

from cra_lang.machine.machine import KIND_ACCEPT, KIND_REJECT, Machine


def machine_to_dict(m: Machine) -> dict[str, Any]:
    def upd(rule) -> dict[str, int]:
        return {m.counters[i]: a for i, a in rule.updates}

    return {
        "name": m.name,
        "horizon": m.horizon,
        "propositions": list(m.propositions),
        "exclusive": m.alphabet.exclusive,
        "alphabet_size": m.num_labels,
        "counters": [{"name": c, "initial": int(v)}
                     for c, v in zip(m.counters, m.initial_counters, strict=True)],
        "features": {k: {"dim": d, "low": lo, "high": hi} for k, (d, lo, hi) in
                     m.features.items()},
        "states": list(m.states),
        "start": m.states[m.start],
        "accept": [s for s, k in zip(m.states, m.kinds, strict=True) if k == KIND_ACCEPT],
        "reject": [s for s, k in zip(m.states, m.kinds, strict=True) if k == KIND_REJECT],
        "transitions": len(m.rules),
        "rules": [
            {
                "source": m.states[r.source],
                "target": m.states[r.target],
                "guard": r.guard,
                "updates": upd(r),
                "reward": m.rewards[r.reward].text,
                "line": r.line,
            }
            for r in m.rules
        ],
        "rewards": [{"text": r.text, "low": r.low, "high": r.high, "constant": r.is_constant}
                    for r in m.rewards],
        "table_shape": list(m.next_state.shape),
        "continuing": m.continuing,
        "success_return": m.success_return,
        "params": dict(m.params),
    }
