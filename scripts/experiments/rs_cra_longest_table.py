"""The worked A^3 B C^3 example of docs/analysis.md: both RS-CRA potentials, every edge.

Prints (markdown) every edge of anbcn's trap-state configuration graph within H = 8 (the length
of the episode A A A B C C C + the paying step), with Φ of Algorithm 8 (shortest path over the
shifted weights, `rs-cra`) and of the longest-simple-path reading (`rs-cra-longest`) at both
ends and the shaped reward w + γΦ(v') - Φ(v) with γ = 1; edges of the A^3 B C^3 run are marked.
Then how the longest-path potential scales with the horizon, and what ω = 1/(2H - 1) does.
Usage: python scripts/experiments/rs_cra_longest_table.py [H]
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

import cra_lang
from cra_lang.analysis.config_graph import edge_arrays
from cra_lang.analysis.emulating_rm import emulate
from cra_lang.analysis.potentials import rs_cra_longest_potential, rs_cra_potential
from cra_lang.analysis.trap_state import trap_state_machine

SPEC = Path(__file__).resolve().parents[2] / "specs" / "letterworld" / "anbcn.cra"
RUN = "A A A B C C C -"  # the A^3 B C^3 episode; '-' (no letter) is the paying step at n = 0


def _fmt(x: float) -> str:
    return f"{x + 0.0:g}"  # + 0.0: no "-0"


def _labels(rm, src: int, dst: int) -> str:
    """The labels that move configuration `src` to `dst` ('-' is the empty label)."""
    alpha = rm.cra.alphabet
    hits = np.flatnonzero((rm.next_state[src] == dst) & ~rm.cut[src])  # cut: not CRA moves
    return ",".join(alpha.format(int(i)) for i in hits)


def _run_edges(rm, cra) -> set[tuple[int, int]]:
    out, v = set(), 0  # configuration 0 is the start
    for tok in RUN.split():
        nxt = int(rm.next_state[v, cra.alphabet.parse_token(tok)])
        out.add((v, nxt))
        v = nxt
    return out


def edge_table(h: int) -> str:
    cra = cra_lang.load_machine(SPEC.read_text())
    rm = emulate(trap_state_machine(cra), h)
    e = edge_arrays(rm)
    short, long_ = rs_cra_potential(cra, h), rs_cra_longest_potential(cra, h)
    ps, pl = (p.phi(rm.states, rm.counters) for p in (short, long_))
    names, run = rm.names(), _run_edges(rm, cra)
    rows = ["| edge | labels | w | Φ rs-cra (v → v') | shaped rs-cra | "
            "Φ rs-cra-longest (v → v') | shaped rs-cra-longest |", "|---|---|---|---|---|---|---|"]
    for s, t, w in zip(e.source.tolist(), e.target.tolist(), e.weight.tolist(), strict=True):
        mark = " **(run)**" if (s, t) in run else ""
        rows.append(f"| {names[s]} → {names[t]}{mark} | {_labels(rm, s, t)} | {_fmt(w)} | "
                    f"{_fmt(ps[s])} → {_fmt(ps[t])} | {_fmt(w + ps[t] - ps[s])} | "
                    f"{_fmt(pl[s])} → {_fmt(pl[t])} | {_fmt(w + pl[t] - pl[s])} |")
    return "\n".join(rows)


def horizon_table(horizons=(8, 20, 50, 100, 200)) -> str:
    """Φ_longest(u0, 0), the bonus of B from (u0, 1) and (u0, 3), raw and with ω = 1/(2H - 1)."""
    cra = cra_lang.load_machine(SPEC.read_text())
    u0, u1 = cra.state_index("u0"), cra.state_index("u1")
    rows = ["| H | Φ(u0, 0) | B bonus from (u0, 1) | from (u0, 3) | A bonus | "
            "ω = 1/(2H−1): Φ(u0, 0) | B bonus from (u0, 1) | A bonus | rs-cra B bonus |",
            "|---|---|---|---|---|---|---|---|---|"]
    for h in horizons:
        p = rs_cra_longest_potential(cra, h)
        om = 1.0 / (2 * h - 1)
        q = rs_cra_longest_potential(cra, h, omega=om)
        s = rs_cra_potential(cra, h)
        rows.append(
            f"| {h} | {_fmt(p(u0, (0,)))} | {_fmt(p(u1, (1,)) - p(u0, (1,)))} | "
            f"{_fmt(p(u1, (3,)) - p(u0, (3,)))} | {_fmt(p(u0, (1,)) - p(u0, (0,)))} | "
            f"{q(u0, (0,)):.3f} | {q(u1, (1,)) - q(u0, (1,)):.3f} | "
            f"{q(u0, (1,)) - q(u0, (0,)):.4f} | {_fmt(s(u1, (1,)) - s(u0, (1,)))} |")
    return "\n".join(rows)


if __name__ == "__main__":
    H = int(sys.argv[1]) if len(sys.argv) > 1 else 8
    print(f"### Every edge of anbcn's trap-state configuration graph, H = {H}, γ = 1\n")
    print(edge_table(H))
    print("\n### The longest-path potential against the horizon\n")
    print(horizon_table())
