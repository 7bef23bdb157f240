"""`cra lsp` without the lsp extra names the pip line and exits 2 (the server itself is tested
through a real client in tests/lsp)."""

from __future__ import annotations

import sys

from cra_lang.cli.main import main


def test_missing_pygls_names_the_extra(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "pygls", None)
    assert main(["lsp"]) == 2
    assert capsys.readouterr().err == (
        "error: cra lsp needs the lsp extra (pygls not installed): "
        "pip install 'cra-lang[lsp]'\n")


def test_help_does_not_need_the_extra(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "pygls", None)
    try:
        main(["lsp", "--help"])
    except SystemExit as exc:
        assert exc.code == 0
    assert "usage: cra lsp" in capsys.readouterr().out
