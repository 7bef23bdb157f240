"""`cra analyze` bounds its work by --max-states before searching (issue 10, item 5)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from cra_lang.analysis.summary import analyze, layer_budget
from cra_lang.cli.main import main
from cra_lang.machine.configurations import reachable, reachable_bound

from .helpers import ANBCN, MAIL, SPARSE, SPECS, machine


class Layers:
    """A progress callback that records how deep the search went."""

    def __init__(self) -> None:
        self.depth = 0

    def __call__(self, depth: int, total: int) -> None:
        self.depth = max(self.depth, depth)


def test_huge_horizon_answers_with_closed_forms_without_materialising():
    m, h = machine(ANBCN), 10**9
    layers = Layers()
    info, rm = analyze(m, h, code=False, progress=layers)
    e = info["emulating_rm"]
    assert rm is None and e["materialised"] is False
    assert info["reachable_configurations"] is None and e["states"] is None
    assert e["states_formula"] == 4 * (h + 1) and e["transitions_formula"] == 2 * (h + 1) * 4
    assert e["configurations_bound"] == 4 * (2 * h + 1)
    assert "closed form" in e["not_materialised_reason"]
    assert layers.depth <= layer_budget(e["max_states"]) < 10_000


def test_bound_within_max_states_searches_in_full():
    m = machine(ANBCN)
    layers = Layers()
    info, rm = analyze(m, 2000, code=False, progress=layers)
    assert info["emulating_rm"]["configurations_bound"] <= info["emulating_rm"]["max_states"]
    assert rm is not None and info["emulating_rm"]["not_materialised_reason"] is None
    assert layers.depth > layer_budget(info["emulating_rm"]["max_states"])  # not cut


def test_sets_that_saturate_are_materialised_past_the_closed_form():
    # the bound is in the billions, but the reachable set stops growing after a few layers
    info, rm = analyze(machine(SPARSE), 10**6, code=False)
    assert info["emulating_rm"]["configurations_bound"] > 10**9
    assert rm is not None and info["reachable_configurations"] == 65


def test_too_many_reachable_still_reported_as_such():
    info, rm = analyze(machine(MAIL), 1000, max_states=1000, code=False)
    assert rm is None
    assert info["emulating_rm"]["not_materialised_reason"].startswith("more than 1,000")


@pytest.mark.parametrize("spec", SPECS, ids=[p.stem for p in SPECS])
def test_reachable_bound_is_an_upper_bound(spec):
    m = machine(spec)
    for h in (1, 3, 12):
        assert len(reachable(m, h)) <= reachable_bound(m, h)


def test_cli_huge_horizon_is_quiet_on_a_pipe(capsys):
    assert main(["analyze", str(ANBCN), "--horizon", str(10**9), "--json", "--no-code"]) == 0
    out = capsys.readouterr()
    assert out.err == ""  # the progress line is for terminals only
    assert json.loads(out.out)["emulating_rm"]["materialised"] is False


@pytest.mark.parametrize("spec", [ANBCN, MAIL], ids=["anbcn", "mail"])
def test_layer_cap_finds_exactly_the_shorter_search(spec):
    m = machine(spec)
    capped = reachable(m, 10**9, max_layers=30)
    short = reachable(m, 30)
    assert not capped.complete
    assert np.array_equal(capped.states, short.states)
    assert np.array_equal(capped.counters, short.counters)
    assert np.array_equal(capped.depth, short.depth)
