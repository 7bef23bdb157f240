"""`cra diff`: product BFS finds a shortest differing trace, or proves equality up to H."""

from __future__ import annotations

import json

import pytest

import cra_lang
from cra_lang.analysis.equivalence import AlphabetMismatch, compare
from cra_lang.cli.main import main

from .helpers import ANBCN, MAIL, machine

TEXT = ANBCN.read_text()


def _variant(old: str, new: str):
    assert old in TEXT
    return cra_lang.load_machine(TEXT.replace(old, new))


def test_a_spec_equals_itself_and_its_reordering():
    lines = TEXT.splitlines()
    rules = [ln for ln in lines if "->" in ln]
    shuffled = "\n".join([ln for ln in lines if "->" not in ln] + rules[::-1])
    assert compare(machine(ANBCN), cra_lang.load_machine(shuffled), 12).difference is None


def test_reward_change_is_found_with_a_shortest_trace():
    b = _variant("reward 1", "reward 2")
    d = compare(machine(ANBCN), b, 10).difference
    assert d is not None and d.step == 4 and d.reward == ("1", "2")
    assert len(d.trace) == 4
    # the trace really differs when replayed
    a = machine(ANBCN)
    labels = [a.alphabet.parse_token(t) for t in d.trace]
    assert a.run(labels)[-1][2] != b.run(labels)[-1][2]


def test_a_late_difference_needs_a_long_enough_horizon():
    # C is no longer a failure in u0: first visible at step 1; a failure on A after B only
    # after A B (step 3 at the earliest: B needs n != 0)
    b = _variant("u1 -> fail on (A or B) and n != 0", "u1 -> fail on B and n != 0\n"
                 "u1 -> u1 on A and n != 0")
    assert compare(machine(ANBCN), b, 2).difference is None
    d = compare(machine(ANBCN), b, 3).difference
    assert d is not None and d.step == 3 and d.trace == ("A", "B", "A")
    assert d.terminal == (True, False)


def test_different_propositions_are_refused():
    with pytest.raises(AlphabetMismatch, match="only in"):
        compare(machine(ANBCN), machine(MAIL), 5)


def test_cli_exit_codes(tmp_path, capsys):
    b = tmp_path / "b.cra"
    b.write_text(TEXT.replace("reward 1", "reward 2"))
    assert main(["diff", str(ANBCN), str(ANBCN), "--horizon", "10"]) == 0
    assert main(["diff", str(ANBCN), str(b), "--horizon", "10"]) == 1
    out = capsys.readouterr().out
    assert "differ at step 4" in out and "cra simulate" in out
    assert main(["diff", str(ANBCN), str(b), "--horizon", "3"]) == 0
    assert main(["diff", str(ANBCN), str(MAIL), "--horizon", "3"]) == 2
    assert main(["diff", str(ANBCN), str(b), "--horizon", "0"]) == 2
    capsys.readouterr()
    assert main(["diff", str(ANBCN), str(b), "--horizon", "6", "--json"]) == 1
    data = json.loads(capsys.readouterr().out)
    assert data["equivalent"] is False and data["difference"]["step"] == 4
