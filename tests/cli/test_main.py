"""The CLI contract other tools rely on: dispatch, usage errors, every shipped spec."""

from __future__ import annotations

from pathlib import Path

import pytest

from cra_lang.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
ANBCN = str(ROOT / "specs/letterworld/anbcn.cra")


def test_usage_errors_exit_2():
    with pytest.raises(SystemExit) as e:
        main(["compile"])
    assert e.value.code == 2
    with pytest.raises(SystemExit) as e:
        main(["frobnicate"])
    assert e.value.code == 2


def test_every_shipped_spec_checks_and_compiles(capsys):
    specs = sorted(str(p) for p in (ROOT / "specs").rglob("*.cra"))
    assert specs
    assert main(["check", *specs]) == 0
    for s in specs:
        assert main(["compile", s, "--emit", "json"]) == 0
