"""The sizes plot reports what `cra analyze --horizon h` reports, at every horizon."""

from __future__ import annotations

import json

import pytest

import cra_lang
from cra_lang.cli.main import main
from cra_lang.view.sizes import plot_svg, sample_horizons, sizes
from tests.view.helpers import ANBCN, MAIL, PUCK


def _analyze(path, h, capsys) -> dict:
    assert main(["analyze", str(path), "--horizon", str(h), "--json", "--no-code"]) == 0
    return json.loads(capsys.readouterr().out)


@pytest.mark.parametrize(("path", "horizons"), [(ANBCN, (1, 5, 37, 100)), (MAIL, (3, 20, 60)),
                                                (PUCK, (10, 40))])
def test_every_horizon_is_cra_analyze(path, horizons, capsys):
    m = cra_lang.load_machine(path)
    top = max(horizons)
    s = sizes(m, top, 2_000_000)
    assert s.searched == top and s.note is None
    for h in horizons:
        info = _analyze(path, h, capsys)
        i = s.horizons.index(h)
        assert s.reachable[i] == info["reachable_configurations"] == info["emulating_rm"]["states"]
        assert s.closed_form[i] == info["emulating_rm"]["states_formula"]
        assert s.states == info["cra"]["states"]


def test_a_bounded_search_says_where_it_stopped():
    m = cra_lang.load_machine(MAIL)
    s = sizes(m, 1000, 5_000)
    assert s.note is not None and "stopped at depth" in s.note
    assert s.searched < 1000 and s.reachable[-1] is None
    exact = sizes(m, s.searched, 2_000_000)
    got = dict(zip(s.horizons, s.reachable, strict=True))
    for h, v in zip(exact.horizons, exact.reachable, strict=True):
        if h in got:
            assert got[h] == v
    assert "<polyline" in plot_svg(s)


def test_sampling_keeps_the_horizon():
    assert sample_horizons(7) == list(range(1, 8))
    hs = sample_horizons(1000)
    assert hs[-1] == 1000 and len(hs) <= 120 and hs == sorted(set(hs))
