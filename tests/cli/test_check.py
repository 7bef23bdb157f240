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


def test_unreadable_inputs_are_one_line_errors(tmp_path, capsys):
    bad = tmp_path / "latin.cra"
    bad.write_bytes(b"machine m\n# caf\xe9\n")
    for path, msg in ((str(bad), f"{bad}:2:6: error: spec is not valid UTF-8 text (byte 0xe9)"),
                      ("/dev/zero", "/dev/zero:1:1: error: spec is larger than 64 MiB"),
                      (str(tmp_path), f"{tmp_path}:1:1: error: cannot read spec: ")):
        assert main(["check", path]) == 1
        err = capsys.readouterr().err
        assert err.startswith(msg) and err.count("\n") == 1, err
