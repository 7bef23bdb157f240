"""`cra view`'s page in a real browser, as a person uses it: click labels, type traces, look.

Headless Chromium from Debian (`apt-get install chromium chromium-driver`), driven through
WebDriver by selenium with Debian's own chromedriver (built from the same source as the
browser, so their versions always match; nothing is downloaded).  Clicks are WebDriver's
element clicks: real pointer events at the element's centre, after it is scrolled into view.
What the page shows after each step is compared with `cra simulate --json` on the same trace.

Screenshots of every shipped spec's drawing are written to $CRA_ARTIFACTS/view/ when that is
set (CI keeps them), else to a temporary folder named at the end of the run.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import struct
import tempfile
from html import unescape
from pathlib import Path

import pytest

import cra_lang
from cra_lang.cli.main import main
from cra_lang.machine.trace import TraceError, parse_trace, run_trace
from cra_lang.view.drawing import draw
from cra_lang.view.page import page
from tests.view.helpers import ANBCN, HOSTILE, PUCK, ROOT, SPECS, hostile_machine

webdriver = pytest.importorskip("selenium.webdriver",
                                reason="selenium is not installed (pip install 'cra-lang[test]')")
from selenium.common.exceptions import NoAlertPresentException  # noqa: E402
from selenium.webdriver.chrome.service import Service  # noqa: E402
from selenium.webdriver.common.by import By  # noqa: E402
from selenium.webdriver.common.keys import Keys  # noqa: E402

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
CHROMEDRIVER = shutil.which("chromedriver")
pytestmark = pytest.mark.skipif(
    CHROMIUM is None or CHROMEDRIVER is None,
    reason="no headless browser: apt-get install chromium chromium-driver (Debian)")

FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--disable-dev-shm-usage", "--hide-scrollbars", "--window-size=1400,1000")
"""Chromium on a closed network: no sandbox (root in containers), nothing fetched at start."""


@pytest.fixture(scope="module")
def browser():
    os.environ.setdefault("SE_AVOID_STATS", "true")
    profile = tempfile.mkdtemp(prefix="cra-view-chromium-")
    opts = webdriver.ChromeOptions()
    opts.binary_location = CHROMIUM
    for flag in (*FLAGS, f"--user-data-dir={profile}"):
        opts.add_argument(flag)
    driver = webdriver.Chrome(options=opts, service=Service(CHROMEDRIVER))
    driver.set_page_load_timeout(30)
    try:
        yield driver
    finally:
        driver.quit()
        shutil.rmtree(profile, ignore_errors=True)


@pytest.fixture(scope="module")
def artifacts(tmp_path_factory):
    root = os.environ.get("CRA_ARTIFACTS")
    out = Path(root) / "view" if root else tmp_path_factory.mktemp("view-screenshots")
    out.mkdir(parents=True, exist_ok=True)
    return out


def _open(browser, tmp_path: Path, spec: Path, *flags: str) -> None:
    out = tmp_path / f"{spec.stem}.html"
    assert main(["view", str(spec), "--out", str(out), *flags]) == 0
    browser.get(out.resolve().as_uri())
    assert browser.find_element(By.CSS_SELECTOR, "[data-cra-view]").get_attribute(
        "data-cra-ready") == "1", "the page's script did not run"


def _simulate(spec: Path, trace: str, capsys) -> list[dict]:
    capsys.readouterr()
    assert main(["simulate", str(spec), "--trace", trace, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


SHOWN = """
const root = document.querySelector("[data-cra-view]");
const text = (sel) => root.querySelector(sel).innerText;
const attrs = (sel, name) => [...root.querySelectorAll(sel)].map((e) => e.getAttribute(name));
return {step: Number(text(".cra-step-n")), state: text(".cra-cur-state"),
        counters: text(".cra-cur-counters"), total: text(".cra-total"),
        verdict: text(".cra-verdict"), message: text(".cra-message"),
        rows: [...root.querySelectorAll(".cra-history tbody tr")].map(
            (tr) => [...tr.querySelectorAll("td")].map((td) => td.innerText)),
        current: attrs("svg .cra-state.cra-current", "data-state"),
        rules: attrs("svg .cra-rule.cra-taken", "data-rule"),
        edges: attrs("svg path.cra-edge.cra-taken", "data-edge")};
"""


def _shown(browser) -> dict:
    """What the stepper shows (the rendered text, `innerText`): the status line's fields, the
    history table and what the drawing marks.  One script call: a WebDriver round trip per
    cell would make the test slow."""
    return browser.execute_script(SHOWN)


def _counters(c: dict) -> str:
    return ", ".join(f"{k}={v}" for k, v in c.items()) or "none"


_EDGES: dict[str, list[int]] = {}


def _edge_of_rule(m) -> list[int]:
    if m.name not in _EDGES:
        _EDGES[m.name] = draw(m).edge_of_rule()
    return _EDGES[m.name]


def _check_against(shown: dict, sim: list[dict], m, labels: list[int]) -> None:
    """The page after len(sim) steps is `cra simulate`'s last step, and its rule is marked."""
    assert shown["step"] == len(sim)
    last = sim[-1] if sim else {"state": m.states[m.start],
                                "counters": dict(zip(m.counters, m.initial()[1], strict=True))}
    assert shown["state"] == last["state"]
    assert shown["counters"] == _counters(last["counters"])
    total = 0.0
    for s in sim:
        total += s["reward"]
    assert float(shown["total"]) == total
    assert shown["current"] == [str(m.states.index(last["state"]))]
    steps, _ = run_trace(m, labels[:len(sim)])
    if steps:
        rule = steps[-1].rule
        assert shown["rules"] == [str(rule)]
        assert shown["edges"] == [str(_edge_of_rule(m)[rule])]
    else:
        assert shown["rules"] == [] and shown["edges"] == []
    rows = shown["rows"]
    assert len(rows) == len(sim) + 1
    for row, s in zip(rows[1:], sim, strict=True):
        assert row[1:4] == [s["label"], s["state"], _counters(s["counters"])]
        assert float(row[4]) == s["reward"]


@pytest.mark.slow
def test_clicking_a_trace_is_cra_simulate(browser, tmp_path, capsys):
    _open(browser, tmp_path, ANBCN)
    m = cra_lang.load_machine(ANBCN)
    trace = "A A A B C C C -"
    sim = _simulate(ANBCN, trace, capsys)
    labels = parse_trace(m.alphabet, trace)
    _check_against(_shown(browser), [], m, labels)
    for i, tok in enumerate(trace.split(), 1):
        browser.find_element(By.CSS_SELECTOR, f'.cra-props button[data-token="{tok}"]').click()
        _check_against(_shown(browser), sim[:i], m, labels)
    shown = _shown(browser)
    assert shown["verdict"] == "done: accepting terminal (success)"
    assert all(not b.is_enabled() for b in browser.find_elements(By.CSS_SELECTOR,
                                                                  ".cra-props button"))
    browser.find_element(By.CSS_SELECTOR, ".cra-back").click()  # one step back
    _check_against(_shown(browser), sim[:-1], m, labels)
    browser.find_element(By.CSS_SELECTOR, ".cra-reset").click()
    _check_against(_shown(browser), [], m, labels)


@pytest.mark.parametrize("trace", ["A A B C C -", "A B B", "B", "- A - B C - A",
                                   "A A A A A B C C C C C", "C", ""])
def test_a_typed_trace_is_cra_simulate(trace, browser, tmp_path, capsys):
    _open(browser, tmp_path, ANBCN)
    m = cra_lang.load_machine(ANBCN)
    box = browser.find_element(By.CSS_SELECTOR, ".cra-trace")
    box.clear()
    box.send_keys(trace, Keys.ENTER)
    sim = _simulate(ANBCN, trace, capsys)
    shown = _shown(browser)
    _check_against(shown, sim, m, parse_trace(m.alphabet, trace))
    left = len(trace.split()) - len(sim)
    assert ("remaining token(s) ignored" in shown["message"]) == (left > 0)


def test_a_bad_token_is_cra_simulates_error(browser, tmp_path):
    _open(browser, tmp_path, ANBCN, "--trace", "A A")
    m = cra_lang.load_machine(ANBCN)
    for bad in ("A D", "A A+B", "A++", "A C+C"):
        with pytest.raises(TraceError) as err:
            parse_trace(m.alphabet, bad)
        box = browser.find_element(By.CSS_SELECTOR, ".cra-trace")
        box.clear()
        box.send_keys(bad, Keys.ENTER)
        shown = _shown(browser)
        assert shown["message"] == f"error: {err.value}"
        assert shown["step"] == 2 and shown["counters"] == "n=2"  # nothing stepped


def test_toggles_step_a_non_exclusive_spec(browser, tmp_path, capsys):
    spec = ROOT / "specs/puckworld/t1t2t3_sparse.cra"
    _open(browser, tmp_path, spec)
    m = cra_lang.load_machine(spec)
    toggles = {p: browser.find_element(By.CSS_SELECTOR, f'.cra-props button[data-prop="{p}"]')
               for p in m.propositions}
    step = browser.find_element(By.CSS_SELECTOR, ".cra-props button.cra-step")
    clicks = [("T1",), (), ("T1",), ("T1", "T3")]  # toggles flipped before each step; T3 fails
    on: set[str] = set()
    tokens = []
    for flip in clicks:
        for p in flip:
            toggles[p].click()
            on ^= {p}
        assert step.text == "step " + ("+".join(p for p in m.propositions if p in on) or "-")
        step.click()
        tokens.append("+".join(p for p in m.propositions if p in on) or "-")
    trace = " ".join(tokens)
    assert trace == "T1 T1 - T1+T3"
    shown = _shown(browser)
    _check_against(shown, _simulate(spec, trace, capsys), m, parse_trace(m.alphabet, trace))
    assert shown["verdict"] == "done: rejecting terminal (fail)" and not step.is_enabled()


def test_feature_rewards_are_shown_as_terms(browser, tmp_path):
    _open(browser, tmp_path, PUCK, "--trace", "T1 T1 - T1")
    m = cra_lang.load_machine(PUCK)
    steps, _ = run_trace(m, parse_trace(m.alphabet, "T1 T1 - T1"), feature_terms=True)
    shown = _shown(browser)
    assert shown["counters"] == "n1=7, n2=10, n3=10" == ", ".join(
        f"{c}={v}" for c, v in zip(m.counters, steps[-1].counters, strict=True))
    assert shown["total"] == "0 + 4 × [-dist(agent, t1)]"
    assert [r[4] for r in shown["rows"][1:]] == ["-dist(agent, t1)"] * 4


@pytest.mark.slow
def test_the_page_says_before_its_script_what_the_script_says(browser, tmp_path):
    """The status line written by Python (read without scripts) equals the script's."""
    patrol = ROOT / "specs/officeworld/patrol_continuing.cra"
    for spec, trace in ((ANBCN, "A A B C"), (ANBCN, "A B B"), (PUCK, "T1 E"), (PUCK, "T1 -"),
                        (patrol, "a b c d a b"), (patrol, "a b c d a b c d")):
        out = tmp_path / "s.html"
        assert main(["view", str(spec), "--out", str(out), "--trace", trace]) == 0
        html = out.read_text(encoding="utf-8")
        static = re.search(r'<div class="cra-status"[^>]*>(.*?)</div>', html, re.S).group(1)
        static_text = " ".join(unescape(re.sub(r"<[^>]+>", "", static)).split())
        browser.get(out.resolve().as_uri())
        live = " ".join(browser.find_element(By.CSS_SELECTOR, ".cra-status").text.split())
        assert live == static_text


def test_hostile_names_run_no_script(browser, tmp_path):
    m = hostile_machine()
    out = tmp_path / "hostile.html"
    out.write_text(page(m, f"spec{HOSTILE}.cra"), encoding="utf-8")
    browser.get(out.resolve().as_uri())
    with pytest.raises(NoAlertPresentException):
        browser.switch_to.alert.text  # noqa: B018
    assert browser.execute_script("return window.__pwned === undefined")
    assert browser.find_element(By.CSS_SELECTOR, "h1.cra-name").text == HOSTILE
    assert browser.title.startswith("</script>")
    # the page's own script still runs (its CSP hash is right) and shows the names as text
    browser.find_element(By.CSS_SELECTOR, ".cra-props button[data-token]").click()
    assert browser.find_element(By.CSS_SELECTOR, ".cra-cur-state").text == f"u0{HOSTILE}"
    assert browser.find_element(By.CSS_SELECTOR, ".cra-cur-counters").text == f"n{HOSTILE}=0"


def _png_size(path: Path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


@pytest.mark.slow
def test_screenshots_of_every_shipped_drawing(browser, tmp_path, artifacts):
    """One PNG per shipped spec's drawing, for a person to look at; and the page of anbcn."""
    written = []
    for spec in SPECS:
        m = cra_lang.load_machine(spec)
        d = draw(m)
        _open(browser, tmp_path, spec)
        browser.set_window_size(max(900, int(d.width) + 80), 1000)
        shot = artifacts / f"{spec.parent.name}-{spec.stem}.png"
        browser.find_element(By.CSS_SELECTOR, ".cra-drawing-wrap").screenshot(str(shot))
        w, h = _png_size(shot)
        assert w >= d.width and h >= d.height
        written.append(shot)
    # the whole page after a trace, its source named as from the checkout (docs/ has one)
    cwd = Path.cwd()
    os.chdir(ROOT)
    try:
        _open(browser, tmp_path, ANBCN.relative_to(ROOT), "--trace", "A A B C")
    finally:
        os.chdir(cwd)
    browser.set_window_size(1100, 800)
    height = browser.execute_script(  # the page's height plus the window's own frame
        "return document.documentElement.scrollHeight + window.outerHeight - window.innerHeight")
    browser.set_window_size(1100, int(height))
    page_shot = artifacts / "page-letterworld-anbcn.png"
    browser.save_screenshot(str(page_shot))
    written.append(page_shot)
    (artifacts / "index.txt").write_text("\n".join(p.name for p in written) + "\n")
    print(f"\ncra view screenshots: {artifacts}")
