"""How the RS-CRA potentials of mail_coffee.cra depend on the horizon (issue 15).

Prints (markdown) Φ of Algorithm 8 (`rs-cra`) and of the longest-simple-path reading
(`rs-cra-longest`) on the configurations a mail episode with M = 1..3 passes through, for
several horizons H (the `rm_horizon` of the OfficeWorldMail study), and the shaping bonus
γΦ(v') − Φ(v) with γ = 1 of the steps that make progress: an item (e), "mailbox empty" (x),
a coffee (f), a delivery (g).  Computed from the compiled spec, nothing typed in.
Usage: python scripts/experiments/mail_potential_horizon.py [H ...]
"""

from __future__ import annotations

import sys
from itertools import pairwise
from pathlib import Path

import cra_lang
from cra_lang.analysis.potentials import rs_cra_longest_potential, rs_cra_potential

SPEC = Path(__file__).resolve().parents[2] / "specs" / "officeworld" / "mail_coffee.cra"


def m3_run() -> list[tuple[str, str, tuple[int, int]]]:
    """The configurations of an M = 3 episode: (label, state, (coffees, deliveries))."""
    return [("start", "collect", (0, 0)), ("e", "collect", (1, 0)), ("e", "collect", (2, 1)),
            ("e", "collect", (3, 2)), ("x", "brew", (3, 2)), ("f", "brew", (2, 2)),
            ("f", "brew", (1, 2)), ("f", "brew", (0, 2)), ("g", "deliver", (0, 1)),
            ("g", "deliver", (0, 0))]


def table(horizons: list[int]) -> str:
    cra = cra_lang.load_machine(SPEC.read_text())
    run = m3_run()
    steps = [f"{lab} → {st}{c}" for lab, st, c in run[1:]]
    head = ["H", "reading", "Φ(collect, 0, 0)", *steps]
    rows = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for h in horizons:
        for name, build in (("rs-cra", rs_cra_potential), ("rs-cra-longest",
                                                           rs_cra_longest_potential)):
            p = build(cra, h)
            phi = [p(cra.state_index(st), c) for _, st, c in run]
            bonus = [f"{b - a + 0.0:+g}" for a, b in pairwise(phi)]
            rows.append(f"| {h} | {name} | {phi[0] + 0.0:g} | " + " | ".join(bonus) + " |")
    return "\n".join(rows)


if __name__ == "__main__":
    hs = [int(a) for a in sys.argv[1:]] or [20, 40, 60, 100]
    print(table(hs))
