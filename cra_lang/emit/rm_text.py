"""Counter-free Machine -> the reward_machines RM text format that `cra import-rm` reads.

Line 1 the initial state, line 2 the terminal states, then `(u1, u2, 'FORMULA',
ConstantRewardFunction(r))`, one line per (u1, u2) pair (the format keys transitions by the pair,
so two rewards for one pair cannot be written and are refused).  FORMULA is a DNF over
one-character propositions: the labels of the pair as minterms (`a` alone for an exclusive
alphabet, where at most one proposition holds; `!a&!b&...` for the empty label).  Longer
proposition names are mapped to the letters a, b, c, ... in declaration order, and the mapping
is written as a comment, with the `cra import-rm` options that read the file back.
"""

from __future__ import annotations

import string

import numpy as np

from cra_lang.machine.machine import Machine

_LETTERS = string.ascii_lowercase + string.ascii_uppercase + string.digits


class RmTextError(ValueError):
    """The machine cannot be written in the RM text format (and why)."""


def proposition_letters(props: tuple[str, ...]) -> dict[str, str]:
    """Each proposition's one-character name in the file (itself if it already is one)."""
    if all(len(p) == 1 for p in props):
        return {p: p for p in props}
    if len(props) > len(_LETTERS):
        raise RmTextError(f"{len(props)} propositions cannot be mapped to one-character names")
    return {p: _LETTERS[i] for i, p in enumerate(props)}


def _minterm(m: Machine, label: int, letters: dict[str, str]) -> str:
    held = m.alphabet.label(label)
    props = m.propositions
    if m.alphabet.exclusive and held:
        return letters[next(iter(held))]
    lits = [letters[p] if p in held else "!" + letters[p] for p in props]
    return "&".join(lits) if lits else "True"


def machine_to_rm_text(m: Machine, header: str | None = None) -> str:
    """The RM text of a counter-free machine with constant rewards."""
    if m.num_counters:
        raise RmTextError("only counter-free machines (reward machines) have an RM text form; "
                          "materialise the emulating RM first")
    if not m.is_constant:
        bad = next(r.text for r in m.rewards if not r.is_constant)
        raise RmTextError(f"reward '{bad}' depends on features; the RM text format has only "
                          f"ConstantRewardFunction")
    letters = proposition_letters(m.propositions)
    n_l = m.next_state.shape[1]
    ns = m.next_state[:, :, 0]
    rid = m.reward_id[:, :, 0]
    const = np.array([r.constant for r in m.rewards])
    lines: list[str] = []
    if header:
        lines.extend(f"# {ln}".rstrip() for ln in header.splitlines())
    if any(letters[p] != p for p in m.propositions):
        lines.append("# propositions: " + ", ".join(f"{letters[p]} = {p}" for p in m.propositions))
    lines.append(f"# re-import: cra import-rm FILE --propositions "
                 f"{''.join(letters[p] for p in m.propositions)}"
                 f"{' --exclusive' if m.alphabet.exclusive else ''}")
    if m.continuing:  # the RM format has no notion of success: say what the spec meant
        bar = f">= {m.success_return:g}" if m.success_return is not None else "> 0"
        lines.append(f"# continuing task: no accepting state; success when the return {bar}")
    terminal = np.flatnonzero(m.terminal)
    lines.append(f"{m.start} # initial state")
    lines.append("[" + ", ".join(str(int(t)) for t in terminal) + "] # terminal states")
    for u in np.flatnonzero(~m.terminal):
        targets: dict[int, list[int]] = {}
        for lab in range(n_l):
            targets.setdefault(int(ns[u, lab]), []).append(lab)
        for v, labs in targets.items():
            values = set(const[rid[u, labs]].tolist())
            if len(values) > 1:
                raise RmTextError(f"state {m.states[u]} reaches {m.states[v]} with different "
                                  f"rewards {sorted(values)}; the RM format keys transitions by "
                                  f"(u1, u2)")
            formula = "True" if len(labs) == n_l else "|".join(
                _minterm(m, lab, letters) for lab in labs)
            r = values.pop()
            r_text = str(int(r)) if float(r).is_integer() else repr(r)
            lines.append(f"({u}, {v}, '{formula}', ConstantRewardFunction({r_text}))")
    return "\n".join(lines) + "\n"
