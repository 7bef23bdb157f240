"""Which propositions a task cannot be completed without (`analysis/needs.py`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

import cra_lang
from cra_lang.analysis.needs import needed_propositions, reachable_states

ROOT = Path(__file__).resolve().parents[2]


def _m(rel: str):
    return cra_lang.load_machine(ROOT / rel)


def test_counters_make_a_proposition_needed():
    """A^n B C^n: on the states alone B suffices (u1 -> done on n == 0); the configurations
    within the horizon show that the A's and C's are needed too."""
    m = _m("specs/letterworld/anbcn.cra")
    assert needed_propositions(m) == ("A", "B", "C")
    without_a = np.array([i for i in range(m.num_labels) if "A" not in m.alphabet.label(i)])
    assert reachable_states(m, without_a)[m.accepting].any()  # the abstraction alone: maybe


def test_alternatives_need_nothing_and_continuing_tasks_have_no_needs():
    assert needed_propositions(_m("specs/compose/coffee_or_mail.cra")) == ()
    assert needed_propositions(_m("specs/compose/coffee_and_mail.cra")) == ("e", "f")
    assert needed_propositions(_m("specs/officeworld/patrol_continuing.cra")) == ()
    assert needed_propositions(_m("examples/frozen_lake/corners.cra")) == ("corner", "goal")
