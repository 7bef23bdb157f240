"""`cra report`: a progress line on a terminal only; a missing extra is a clear error."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from cra_lang.analysis.report import sweep
from cra_lang.api import load_machine
from cra_lang.cli.main import main
from tests.cli.tty import TTY

ANBCN = Path(__file__).resolve().parents[2] / "specs" / "letterworld" / "anbcn.cra"


@pytest.mark.parametrize("module, flags", [("radon", []), ("matplotlib", ["--no-code"])])
def test_missing_extra_names_the_analysis_extra(module, flags, monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, module, None)
    assert main(["report", str(ANBCN), "--horizons", "5", "--out", str(tmp_path),
                 *flags]) == 2
    err = capsys.readouterr().err
    assert module in err and "pip install 'cra-lang[analysis]'" in err
    assert not any(tmp_path.iterdir())


def test_sweep_reports_each_horizon_before_it():
    seen: list[tuple[int, int, int]] = []
    rows = sweep(load_machine(ANBCN), [5, 10], code=False,
                 on_row=lambda i, n, h: seen.append((i, n, h)))
    assert seen == [(1, 2, 5), (2, 2, 10)] and [r["horizon"] for r in rows] == [5, 10]


@pytest.mark.slow
def test_progress_line_only_on_a_terminal(monkeypatch, tmp_path, capsys):
    pytest.importorskip("matplotlib")
    argv = ["report", str(ANBCN), "--horizons", "5,10", "--no-code"]
    assert main([*argv, "--out", str(tmp_path / "a")]) == 0
    assert capsys.readouterr().err == ""
    fake = TTY()
    monkeypatch.setattr(sys, "stderr", fake)
    assert main([*argv, "--out", str(tmp_path / "b")]) == 0
    assert "\rcra report: horizon 5 (1/2)" in fake.getvalue()
    assert "horizon 10 (2/2)" in fake.getvalue()


def test_analyze_names_the_analysis_extra_unless_no_code(monkeypatch, capsys):
    from pathlib import Path

    from cra_lang.cli.main import main

    spec = str(Path(__file__).resolve().parents[2] / "specs" / "letterworld" / "anbcn.cra")
    monkeypatch.setitem(__import__("sys").modules, "radon", None)
    assert main(["analyze", spec, "--horizon", "5"]) == 2
    assert "pip install 'cra-lang[analysis]'" in capsys.readouterr().err
    assert main(["analyze", spec, "--horizon", "5", "--no-code"]) == 0


def test_out_an_existing_file_is_refused_before_the_sweep(tmp_path, capsys):
    target = tmp_path / "report.txt"
    target.write_text("keep me")
    assert main(["report", str(ANBCN), "--horizons", "5", "--no-code", "--out",
                 str(target)]) == 2
    assert capsys.readouterr().err.strip() == f"error: --out {target} exists and is not a " \
                                              f"directory"
    assert target.read_text() == "keep me"
    assert main(["report", str(ANBCN), "--horizons", "5", "--no-code", "--max-states", "-3",
                 "--out", str(tmp_path / "r")]) == 2
    assert "--max-states must be positive" in capsys.readouterr().err
