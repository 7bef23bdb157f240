"""Machine -> a standalone, dependency-free Python module implementing its reward function.

This is the "implementing code" of Figure 4.7 (Bester 2024, Section 4.5.2): a user could ship
it, and its cyclomatic complexity is what `cra analyze` measures.  The code is readable if/elif
over the machine's rules (not tables): one `if state == ...` block per state, then one branch per
rule in the order `lower` gives them (guarded rules, then `otherwise`).  Guards and reward terms
are translated token by token from their `.cra` text, whose names are the machine's own.
"""

from __future__ import annotations

import re

from cra_lang.machine.machine import Machine

_TOKEN = re.compile(r"\s*(?:(==|!=|\*\*|[()\[\],+\-*/^])|(\d+(?:\.\d+)?(?:[eE][+-]?\d+)?)"
                    r"|([A-Za-z_]\w*))")
_FUNCS = {"abs": "abs", "sqrt": "_sqrt", "min": "min", "max": "max", "norm": "_norm",
          "dist": "_dist"}
_HELPERS = {
    "_sqrt": "def _sqrt(x):\n    return math.sqrt(x)\n",
    "_norm": "def _norm(v):\n    return math.sqrt(sum(x * x for x in v))\n",
    "_dist": "def _dist(u, v):\n    return math.sqrt(sum((a - b) ** 2 for a, b in zip(u, v)))\n",
}


def _tokens(text: str) -> list[str]:
    out, pos = [], 0
    text = text.rstrip()
    while pos < len(text):
        m = _TOKEN.match(text, pos)
        if not m or m.end() == pos:
            raise ValueError(f"cannot translate {text!r} at {pos}")
        out.append(m.group(m.lastindex or 0))
        pos = m.end()
    return out


def guard_to_python(m: Machine, guard: str) -> str:
    """A `.cra` guard as a Python expression over `labels` and `counters`."""
    props, counters = set(m.propositions), list(m.counters)
    out = []
    for tok in _tokens(guard):
        if tok in ("and", "or", "not", "(", ")", "==", "!=") or tok.isdigit():
            out.append(tok)
        elif tok in ("true", "false"):
            out.append("True" if tok == "true" else "False")
        elif tok in props:
            out.append(f"{tok!r} in labels")
        elif tok in counters:
            out.append(f"counters[{counters.index(tok)}]")
        else:
            raise ValueError(f"unknown name {tok!r} in guard {guard!r}")
    return " ".join(out).replace("( ", "(").replace(" )", ")")


def term_to_python(m: Machine, text: str, used: set[str]) -> str:
    """A reward term as a Python expression over `features` (numbers as floats)."""
    toks = _tokens(text)
    out = []
    for i, tok in enumerate(toks):
        nxt = toks[i + 1] if i + 1 < len(toks) else ""
        if re.fullmatch(r"[A-Za-z_]\w*", tok):
            if nxt == "(":
                if tok not in _FUNCS:
                    raise ValueError(f"unknown function {tok!r} in reward {text!r}")
                if _FUNCS[tok] in _HELPERS:  # abs, min, max are Python builtins
                    used.add(_FUNCS[tok])
                out.append(_FUNCS[tok])
            elif tok in m.features:
                out.append(f"features[{tok!r}]")
            else:
                raise ValueError(f"unknown feature {tok!r} in reward {text!r}")
        elif tok == "^":
            out.append("**")
        elif tok[0].isdigit():
            out.append(tok if i and toks[i - 1] == "[" else repr(float(tok)))
        else:
            out.append(tok)
    code = " ".join(out)
    for a, b in (("( ", "("), (" )", ")"), (" ,", ","), (" [ ", "["), ("[ ", "["), (" ]", "]")):
        code = code.replace(a, b)
    return re.sub(r"(\w) \(", r"\1(", code)


def machine_to_python(m: Machine) -> str:
    """The module text; `step(state, counters, labels, features=None)` is its entry point."""
    names = list(m.states)
    used: set[str] = set()
    rewards = {}
    for i, r in enumerate(m.rewards):
        rewards[i] = repr(float(r.constant)) if r.is_constant else term_to_python(m, r.text, used)
    k = m.num_counters
    body: list[str] = []
    by_source: dict[int, list] = {}
    for r in m.rules:
        by_source.setdefault(r.source, []).append(r)
    for u, name in enumerate(names):
        if m.terminal[u]:
            continue
        body.append(f"    if state == {name!r}:")
        rules = sorted(by_source.get(u, []), key=lambda r: r.guard == "otherwise")
        first = True
        for r in rules:
            upd = dict(r.updates)
            if upd:
                cs = ", ".join(f"counters[{j}] {'+' if upd[j] >= 0 else '-'} {abs(upd[j])}"
                               if j in upd else f"counters[{j}]" for j in range(k))
                new_c = f"({cs},)" if k == 1 else f"({cs})"
            else:
                new_c = "counters"
            ret = f"return {names[r.target]!r}, {new_c}, {rewards[r.reward]}"
            if r.guard == "otherwise":
                body.append(f"        {ret}" if first else f"        else:\n            {ret}")
                break
            body.append(f"        {'if' if first else 'elif'} {guard_to_python(m, r.guard)}:")
            body.append(f"            {ret}")
            first = False
        else:
            body.append("        return state, counters, 0.0  # no rule fires: stay")
    terminal = sorted(n for n, t in zip(names, m.terminal, strict=True) if t)
    accepting = sorted(n for n, t in zip(names, m.accepting, strict=True) if t)
    init = tuple(int(c) for c in m.initial_counters)
    head = [
        f'"""Reward function of the counting reward automaton {m.name!r}.',
        "",
        "Generated by `cra compile --emit python`; standalone (standard library only).",
        "`labels` is the set of propositions that hold this step; `counters` a tuple in the order",
        f"{', '.join(m.counters) or '(no counters)'}; `features` a mapping name -> number or "
        "sequence",
        'for reward terms.  Terminal states stay put with reward 0.',
        '"""',
        "",
    ]
    if used:
        head += ["import math", "", ""]
        for h in sorted(used):
            head += [_HELPERS[h], ""]
    head += [
        f"START = {names[m.start]!r}",
        f"INITIAL_COUNTERS = {init!r}",
        f"TERMINAL = frozenset({terminal!r})" if terminal else "TERMINAL = frozenset()",
        f"ACCEPTING = frozenset({accepting!r})" if accepting else "ACCEPTING = frozenset()",
        "",
        "",
        "def step(state, counters, labels, features=None):",
        '    """One transition: (next state, next counters, reward)."""',
    ]
    tail = [
        "    if state in TERMINAL:",
        "        return state, counters, 0.0",
        '    raise ValueError(f"unknown state {state!r}")',
    ]
    return "\n".join(head + body + tail) + "\n"
