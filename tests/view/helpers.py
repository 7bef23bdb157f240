"""Shared by the view tests: the shipped specs, and machines with hostile names."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import cra_lang

ROOT = Path(__file__).resolve().parents[2]
SPECS = sorted(p for p in (ROOT / "specs").rglob("*.cra"))
ANBCN = ROOT / "specs/letterworld/anbcn.cra"
MAIL = ROOT / "specs/officeworld/mail_coffee.cra"
PUCK = ROOT / "specs/puckworld/t1t2t3_dense.cra"
COMPOSED = ROOT / "specs/compose/coffee_and_mail.cra"
SHOWCASE = (ANBCN, MAIL, PUCK, COMPOSED)
"""The specs the issue names: the thesis's anbcn, OfficeWorld mail, PuckWorld, a composition."""

HOSTILE = "</script><script>window.__pwned=1</script><img src=x onerror=window.__pwned=2>"


def hostile_machine():
    """anbcn renamed: the machine, a state, a proposition and a counter carry markup."""
    m = cra_lang.load_machine(ANBCN)
    states = (f"u0{HOSTILE}", *m.states[1:])
    alphabet = dataclasses.replace(m.alphabet, propositions=(f"A{HOSTILE}", *m.propositions[1:]))
    return dataclasses.replace(m, name=HOSTILE, states=states, alphabet=alphabet,
                               counters=(f"n{HOSTILE}",))
