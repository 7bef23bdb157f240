"""`cra diff`: product BFS finds a shortest differing trace, or proves equality up to H."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cra_lang
from cra_lang.analysis.equivalence import AlphabetMismatch, SearchLimit, _KeySet, compare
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


def test_an_unbounded_counter_stops_at_the_pair_limit():
    """anbcn's counter grows with every A: each layer adds pairs, so a horizon of 10^20 would
    run until memory is gone; past max_pairs the comparison says how far it got."""
    m = machine(ANBCN)
    with pytest.raises(SearchLimit, match=r"no difference on traces of length < \d+, but step "
                                          r"\d+ would take the comparison past 300 "):
        compare(m, m, 10**20, max_pairs=300)
    assert compare(m, m, 99, max_pairs=300).pairs_explored <= 300
    with pytest.raises(ValueError, match="pair limit"):
        compare(m, m, 5, max_pairs=0)


def test_progress_is_reported_per_layer():
    m = machine(ANBCN)
    seen: list[tuple[int, int]] = []
    result = compare(m, m, 20, progress=lambda step, pairs: seen.append((step, pairs)))
    assert [s for s, _ in seen] == list(range(1, len(seen) + 1))
    assert seen[-1][1] == result.pairs_explored


def test_cli_pair_limit_is_one_line_exit_2(capsys):
    assert main(["diff", str(ANBCN), str(ANBCN), "--horizon", "99999999999999999999",
                 "--max-pairs", "500"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "raise --max-pairs or lower --horizon" in err
    assert main(["diff", str(ANBCN), str(ANBCN), "--horizon", "5", "--max-pairs", "0"]) == 2
    assert "--max-pairs must be in [1, 2147483647] (got 0)" in capsys.readouterr().err


@settings(max_examples=60, deadline=None)
@given(st.lists(st.lists(st.integers(-50, 50), max_size=12), max_size=20))
def test_key_set_is_a_set(batches):
    """The runs of halving size answer membership exactly as a Python set does."""
    keys = _KeySet(np.array([0], dtype=np.int64))
    reference = {0}
    for batch in batches:
        probe = np.array(sorted(set(batch)), dtype=np.int64)
        assert keys.contains(probe).tolist() == [int(k) in reference for k in probe]
        fresh = probe[~keys.contains(probe)]
        keys.add(fresh)
        reference.update(int(k) for k in fresh)
        assert all(np.all(r[1:] > r[:-1]) for r in keys.runs)
        assert sorted(np.concatenate(keys.runs).tolist()) == sorted(reference)
