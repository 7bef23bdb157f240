"""`cra check`: output and exit codes."""

from __future__ import annotations

from pathlib import Path

from cra_lang.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
ANBCN = str(ROOT / "specs/letterworld/anbcn.cra")


def test_check_ok(capsys):
    assert main(["check", ANBCN]) == 0
    assert "ok" in capsys.readouterr().out


def test_missing_file_is_a_diagnostic(capsys):
    assert main(["check", "no/such/file.cra"]) == 1
    assert "no/such/file.cra:1:1: error: cannot read spec" in capsys.readouterr().err
