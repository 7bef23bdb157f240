"""require_extra: a missing module is named with the extra's pip line, nothing is imported."""

from __future__ import annotations

import sys

from cra_lang.extras import install_line, is_available, missing_extra, require_extra


def test_present_modules_pass_quietly(capsys):
    assert require_extra(("json", "numpy"), "rl", "cra x")
    assert capsys.readouterr().err == ""


def test_missing_modules_are_named(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    assert not is_available("matplotlib")
    assert not is_available("no_such_module_cra_test")
    assert not require_extra(("matplotlib", "numpy", "no_such_module_cra_test"), "analysis",
                             "cra report")
    err = capsys.readouterr().err
    assert err == ("error: cra report needs the analysis extra (matplotlib, "
                   "no_such_module_cra_test not installed): pip install 'cra-lang[analysis]'\n")


def test_install_lines():
    assert install_line("bench") == "pip install 'cra-lang[bench]'"
    assert install_line("deep").startswith("pip install torch==")
    assert missing_extra(("json",), "rl", "cra x") is None
