"""The page: self-contained, escaped, and saying before its script runs what the script says."""

from __future__ import annotations

import base64
import hashlib
import json
import re
import xml.etree.ElementTree as ET

import pytest

import cra_lang
from cra_lang.machine.trace import parse_trace, run_trace
from cra_lang.view.drawing import draw
from cra_lang.view.page import js_number, page, static, widget
from tests.view.helpers import ANBCN, HOSTILE, PUCK, SHOWCASE, hostile_machine


def _data(html: str) -> dict:
    m = re.search(r'<script type="application/json" class="cra-data">(.*?)</script>', html, re.S)
    assert m is not None
    return json.loads(m.group(1))


@pytest.mark.parametrize("path", SHOWCASE, ids=lambda p: p.stem)
def test_page_is_self_contained(path):
    html = page(cra_lang.load_machine(path), str(path))
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", html)
    assert "@import" not in html and "url(http" not in html
    # the CSP admits exactly the page's own script and stylesheet
    for name, kind in (("view.js", "script-src"), ("view.css", "style-src")):
        digest = base64.b64encode(hashlib.sha256(static(name).encode()).digest()).decode()
        assert f"{kind} 'sha256-{digest}'" in html
    assert "default-src 'none'" in html


@pytest.mark.parametrize("path", SHOWCASE, ids=lambda p: p.stem)
def test_drawing_is_well_formed_svg_with_every_state_and_rule(path):
    m = cra_lang.load_machine(path)
    root = ET.fromstring(draw(m).svg)
    ns = {"s": "http://www.w3.org/2000/svg"}
    states = root.findall(".//s:g[@data-state]", ns)
    assert sorted(int(g.get("data-state")) for g in states) == list(range(m.num_states))
    rules = root.findall(".//s:g[@data-rule]", ns)
    assert sorted(int(g.get("data-rule")) for g in rules) == list(range(len(m.rules)))
    text = "".join(root.itertext())
    for r in m.rules:
        assert r.guard.split()[0] in text
    kinds = {g.get("data-state"): g.get("class") for g in states}
    assert "cra-accept" in kinds[str(m.kinds.index("accept"))]
    assert "cra-initial" in kinds[str(m.start)]


def test_tables_are_the_machines():
    m = cra_lang.load_machine(PUCK)
    d = _data(widget(m))
    assert d["shape"] == list(m.next_state.shape)
    assert d["next"] == m.next_state.reshape(-1).tolist()
    assert d["delta"] == m.delta.reshape(-1).tolist()
    assert d["rule"] == m.rule_id.reshape(-1).tolist()
    values = [r["value"] for r in d["rewards"]]
    assert values == [r.constant if r.is_constant else None for r in m.rewards]
    assert None in values and -10.0 in values  # feature terms are shown, not stepped


def test_hostile_names_are_escaped_everywhere():
    m = hostile_machine()
    html = page(m, f"spec{HOSTILE}.cra", parse_trace(m.alphabet, "-"))
    block = re.search(r'<script type="application/json" class="cra-data">(.*?)</script>', html,
                      re.S).group(1)
    assert "<" not in block and ">" not in block and "&" not in block
    assert json.loads(block)["name"] == HOSTILE  # JSON.parse reads it back intact
    # the only elements are ours: two scripts (the data, the page's own), no <img>, and the
    # markup of the names survives only as text
    assert html.count("<script") == 2 and "<img" not in html
    assert "</script><script>window" not in html
    assert html.count("&lt;/script&gt;&lt;script&gt;window.__pwned=1") >= 5
    ET.fromstring(draw(m).svg)  # still well-formed


@pytest.mark.parametrize(("x", "js"), [
    (0.0, "0"), (-0.0, "0"), (1.0, "1"), (-10.0, "-10"), (0.1 + 0.2, "0.30000000000000004"),
    (100.0, "100"), (1e21, "1e+21"), (1e20, "100000000000000000000"), (1.5e-7, "1.5e-7"),
    (1e-6, "0.000001"), (123456.789, "123456.789"), (2.5e-5, "0.000025"),
])
def test_js_number_prints_as_javascript_does(x, js):
    assert js_number(x) == js


def test_static_status_is_the_trace_end():
    m = cra_lang.load_machine(ANBCN)
    labels = parse_trace(m.alphabet, "A A B C C - A")
    html = widget(m, labels)
    steps, left = run_trace(m, labels)
    assert left == 1 and _data(html)["trace"] == [s.label for s in steps]
    assert '<span class="cra-cur-state">done</span>' in html
    assert '<span class="cra-total">1</span>' in html
    assert "done: accepting terminal (success)" in html
    assert "1 remaining token(s) ignored" in html
    assert 'class="cra-state cra-accept cra-current"' in html
    assert html.count("cra-taken") == 3  # the edge, its label and the rule


def test_feature_terms_are_shown_as_terms():
    m = cra_lang.load_machine(PUCK)
    html = widget(m, parse_trace(m.alphabet, "T1 T1 -"))
    assert "0 + 3 × [-dist(agent, t1)]" in html
    assert "counters</b> <span class=\"cra-cur-counters\">n1=8, n2=10, n3=10" in html
