"""Machine -> `.cra` text, from its rules: exports of derived machines (emulating RM, trap state).

Derived machines exist only as `Machine`s, not as IR, so this prints the declarations from the
machine and one line per `Rule` (guards are already `.cra` text).  Guarded rules come first and
`otherwise` rules last, the order `lower` gives them, so re-loading the text gives the same
tables.
"""

from __future__ import annotations

from cra_lang.machine.machine import KIND_ACCEPT, KIND_NORMAL, KIND_REJECT, Machine


def _num(v: float) -> str:
    return str(int(v)) if float(v).is_integer() and abs(v) < 1e15 else repr(float(v))


def machine_to_spec(m: Machine, header: str | None = None) -> str:
    out: list[str] = []
    if header:
        out.extend(f"# {line}".rstrip() for line in header.splitlines())
    out.append(f"machine {m.name}")
    if m.horizon is not None:
        out.append(f"horizon {m.horizon}")
    if m.propositions:
        out.append(f"propositions {', '.join(m.propositions)}"
                   f"{' exclusive' if m.alphabet.exclusive else ''}")
    if m.counters:
        cs = ", ".join(c if int(v) == 0 else f"{c} = {int(v)}"
                       for c, v in zip(m.counters, m.initial_counters, strict=True))
        out.append(f"counters {cs}")
    if m.features:
        fs = [f"{name}{'' if dim is None else f'[{dim}]'} in [{_num(lo)}, {_num(hi)}]"
              for name, (dim, lo, hi) in m.features.items()]
        out.append("features " + ", ".join(fs))
    names = list(m.states)
    for kind, kw in ((KIND_NORMAL, "states"), (KIND_ACCEPT, "accept"), (KIND_REJECT, "reject")):
        group = [n for n, k in zip(names, m.kinds, strict=True) if k == kind]
        if group:
            out.append(f"{kw} {', '.join(group)}")
    out.append(f"start {names[m.start]}")
    out.append("")
    for r in sorted(m.rules, key=lambda r: (r.source, r.guard == "otherwise")):
        trig = "otherwise" if r.guard == "otherwise" else f"on {r.guard}"
        line = f"{names[r.source]} -> {names[r.target]} {trig}"
        if r.updates:
            line += " do " + ", ".join(
                f"{m.counters[i]} {'+=' if a >= 0 else '-='} {abs(a)}" for i, a in r.updates)
        text = m.rewards[r.reward].text
        if text != "0":
            line += f" reward {text}"
        out.append(line)
    return "\n".join(out) + "\n"
