"""Golden tests: every malformed spec in tests/golden/diagnostics gives exactly its diagnostic.

Regenerate the expected files after an intended change of wording with
`python tests/lang/test_diagnostics.py --update` and review the diff.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import sys
from pathlib import Path

import pytest

from cra_lang.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
GOLDEN = Path("tests/golden/diagnostics")
CASES = sorted((ROOT / GOLDEN).glob("*.cra"))


def run_check(rel: Path) -> str:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["check", str(rel)])
    return f"{err.getvalue()}{out.getvalue()}exit: {code}\n"


@pytest.fixture(autouse=True)
def _at_root(monkeypatch):
    monkeypatch.chdir(ROOT)


def test_catalogue_is_large_enough():
    assert len(CASES) >= 25


SLOW_CASES = {"ltlf_too_large"}  # builds 20,000 DFA states before refusing (~5-14 s)


@pytest.mark.parametrize("case", [
    pytest.param(c, id=c.stem, marks=[pytest.mark.slow] if c.stem in SLOW_CASES else [])
    for c in CASES])
def test_golden(case: Path):
    expected = case.with_suffix(".expected").read_text(encoding="utf-8")
    assert run_check(GOLDEN / case.name) == expected


@pytest.mark.parametrize("case", CASES[:5], ids=[c.stem for c in CASES[:5]])
def test_json_format_has_locations(case: Path, capsys):
    code = main(["check", "--format", "json", str(GOLDEN / case.name)])
    data = json.loads(capsys.readouterr().out)
    assert data["file"].endswith(case.name)
    errors = [d for d in data["diagnostics"] if d["severity"] == "error"]
    assert code == (1 if errors else 0)
    for d in data["diagnostics"]:
        assert d["line"] >= 1 and d["column"] >= 1 and d["message"]


def test_every_error_case_fails_and_every_warning_case_passes():
    for case in CASES:
        expected = case.with_suffix(".expected").read_text(encoding="utf-8")
        has_error = ": error: " in expected
        assert expected.endswith(f"exit: {1 if has_error else 0}\n"), case.name


if __name__ == "__main__" and "--update" in sys.argv:
    os.chdir(ROOT)
    for case in CASES:
        case.with_suffix(".expected").write_text(run_check(GOLDEN / case.name), encoding="utf-8")
    print(f"updated {len(CASES)} golden files")


def test_a_long_line_is_shown_as_a_window_around_the_caret():
    from cra_lang.lang.diagnostics import WINDOW, Diagnostic, Location, render

    line = "a" * 3_000_000 + "@" + "b" * 2_000_000
    text = f"first\n{line}\nlast\n"
    diag = Diagnostic("error", "bad", Location("f.cra", 2, 3_000_001, 2, 3_000_002))
    out = render(diag, {"f.cra": text}).splitlines()
    assert out[0] == "f.cra:2:3000001: error: bad"
    assert out[1].startswith("    ...") and out[1].endswith("...")
    assert len(out[1]) <= WINDOW + 10
    assert out[2].index("^") == out[1].index("@")


def test_a_short_line_is_shown_whole_and_a_huge_message_is_clipped():
    from cra_lang.lang.diagnostics import MAX_MESSAGE, Diagnostic, Location, render

    diag = Diagnostic("error", "unknown proposition '" + "Q" * 10**6 + "'",
                      Location("f.cra", 1, 4, 1, 5))
    assert len(diag.message) == MAX_MESSAGE and diag.message.endswith("...")
    assert render(diag, {"f.cra": "on Q\n"}).splitlines()[1:] == ["    on Q", "       ^"]
