"""Machine -> Graphviz DOT, with guards, updates and rewards on the edges."""

from __future__ import annotations

from cra_lang.machine.machine import KIND_ACCEPT, KIND_REJECT, Machine, Rule


def _q(s: str) -> str:
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def rule_parts(m: Machine, r: Rule) -> tuple[str, str, str]:
    """(guard, counter updates, reward) as an edge shows them; '' for no update, reward 0.

    The one spelling of a transition on a drawing: DOT edges and `cra view` use it.
    """
    updates = ", ".join(f"{m.counters[c]} {'+=' if a >= 0 else '-='} {abs(a)}"
                        for c, a in r.updates)
    rew = m.rewards[r.reward].text
    return r.guard, updates, "" if rew == "0" else f"r = {rew}"


def machine_to_dot(m: Machine) -> str:
    out = [f"digraph {_q(m.name)} {{", "  rankdir=LR;", '  node [fontname="Helvetica"];',
           '  edge [fontname="Helvetica", fontsize=10];',
           '  __start [shape=point, width=0.1, label=""];']
    for i, (s, kind) in enumerate(zip(m.states, m.kinds, strict=True)):
        if kind == KIND_ACCEPT:
            attrs = 'shape=doublecircle, style=filled, fillcolor="#c8f7c5"'
        elif kind == KIND_REJECT:
            attrs = 'shape=doubleoctagon, style=filled, fillcolor="#f7c5c5"'
        else:
            attrs = "shape=circle"
        out.append(f"  {_q(s)} [{attrs}];")
        if i == m.start:
            out.append(f"  __start -> {_q(s)};")
    for r in m.rules:
        label = " / ".join(p for p in rule_parts(m, r) if p)
        out.append(f"  {_q(m.states[r.source])} -> {_q(m.states[r.target])} "
                   f"[label={_q(label)}];")
    out.append("}")
    return "\n".join(out) + "\n"
