"""Shared fixtures for the analysis tests: shipped specs and small hand-written ones."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import cra_lang

ROOT = Path(__file__).resolve().parents[2]
SPECS = sorted((ROOT / "specs").rglob("*.cra"))
ANBCN = ROOT / "specs" / "letterworld" / "anbcn.cra"
MAIL = ROOT / "specs" / "officeworld" / "mail_coffee.cra"
DENSE = ROOT / "specs" / "puckworld" / "t1t2t3_dense.cra"
SPARSE = ROOT / "specs" / "puckworld" / "t1t2t3_sparse.cra"

# The reward machine of Figure 6.1 (Section 6.2.2): A^3 B C^3 with reward 1 on completion.
A3BC3 = """
machine a3bc3
propositions A, B, C exclusive
states u0, u1, u2, u3, u4, u5, u6
accept done
reject fail
start u0
u0 -> u1 on A
u1 -> u2 on A
u2 -> u3 on A
u3 -> u4 on B
u4 -> u5 on C
u5 -> u6 on C
u6 -> done on C reward 1
u0 -> u0 on not (A or B or C)
u1 -> u1 on not (A or B or C)
u2 -> u2 on not (A or B or C)
u3 -> u3 on not (A or B or C)
u4 -> u4 on not (A or B or C)
u5 -> u5 on not (A or B or C)
u6 -> u6 on not (A or B or C)
u0 -> fail otherwise
u1 -> fail otherwise
u2 -> fail otherwise
u3 -> fail otherwise
u4 -> fail otherwise
u5 -> fail otherwise
u6 -> fail otherwise
"""

NO_GOAL = """
machine nogoal
horizon 10
propositions a
counters n
states u0
reject fail
start u0
u0 -> u0 on a do n += 1
u0 -> fail otherwise
"""


@cache
def machine(path: Path):
    return cra_lang.load_machine(path)


def small_horizon(m, cap: int = 12) -> int:
    return min(m.horizon or cap, cap)
