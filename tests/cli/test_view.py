"""`cra view`: the page it writes, its flags and its one-line errors."""

from __future__ import annotations

import subprocess
import sys

import pytest

from cra_lang.cli.main import main
from tests.view.helpers import ANBCN, ROOT, SPECS


@pytest.mark.parametrize("path", SPECS, ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_every_shipped_spec_has_a_page(path, tmp_path, capsys):
    out = tmp_path / "v.html"
    assert main(["view", str(path), "--out", str(out)]) == 0
    html = out.read_text(encoding="utf-8")
    assert html.startswith("<!DOCTYPE html>") and "<svg" in html and "cra-data" in html
    assert capsys.readouterr().out == f"wrote {out}\n"


def test_default_out_is_the_spec_name_here(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["view", str(ANBCN)]) == 0
    assert (tmp_path / "anbcn.html").is_file()


def test_out_dash_writes_the_page_to_stdout(capsys):
    assert main(["view", str(ANBCN), "--out", "-", "--trace", "A B"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("<!DOCTYPE html>") and "wrote" not in out


def test_open_opens_the_written_page(tmp_path, monkeypatch, capsys):
    opened = []
    monkeypatch.setattr("webbrowser.open", lambda url: opened.append(url) or True)
    out = tmp_path / "v.html"
    assert main(["view", str(ANBCN), "--out", str(out), "--open"]) == 0
    assert opened == [out.resolve().as_uri()]


@pytest.mark.parametrize(("argv", "code", "why"), [
    (["--out", "/nonexistent-dir/v.html"], 1, "error: cannot write --out /nonexistent-dir/v.html:"),
    (["--trace", "A D"], 2, "error: --trace: trace token 2 'D': unknown proposition 'D'"),
    (["--horizon", "0"], 2, "error: --horizon must be a positive integer"),
    (["--max-states", "-3"], 2, "error: --max-states must be a positive integer"),
    (["--param", "N=3"], 2, "cra: error: "),
])
def test_flag_errors_are_one_line(argv, code, why, capsys):
    assert main(["view", str(ANBCN), *argv]) == code
    err = capsys.readouterr().err
    assert err.startswith(why) and err.count("\n") == 1 and "Traceback" not in err


def test_out_a_directory_is_refused(tmp_path, capsys):
    assert main(["view", str(ANBCN), "--out", str(tmp_path)]) == 2
    assert capsys.readouterr().err == f"error: --out {tmp_path} is a directory; name the " \
                                      f"page's file\n"


def test_unwritable_out_is_one_line(tmp_path, capsys):
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        code = main(["view", str(ANBCN), "--out", str(locked / "v.html")])
        err = capsys.readouterr().err
    finally:
        locked.chmod(0o700)
    if code == 0:
        pytest.skip("running as a user that may write anywhere (root)")
    assert code == 1 and err == f"error: cannot write --out {locked / 'v.html'}: " \
                                "Permission denied\n"


def test_spec_errors_are_located(tmp_path, capsys):
    bad = tmp_path / "bad.cra"
    bad.write_text("machine m\nstates u\nstart u\nu -> fial on p\n")
    assert main(["view", str(bad), "--out", str(tmp_path / "v.html")]) == 1
    err = capsys.readouterr().err
    assert f"{bad}:4:" in err and "Traceback" not in err
    assert not (tmp_path / "v.html").exists()


def test_a_spec_without_horizon_says_how_to_plot(tmp_path, capsys):
    spec = tmp_path / "h.cra"
    spec.write_text("machine h\npropositions p\nstates s\nstart s\naccept d\ns -> d on p "
                    "reward 1\ns -> s otherwise\n")
    out = tmp_path / "v.html"
    assert main(["view", str(spec), "--out", str(out)]) == 0
    assert "pass --horizon H" in out.read_text()
    assert main(["view", str(spec), "--out", str(out), "--horizon", "5"]) == 0
    assert "cra-sizes-plot" in out.read_text()


def test_param_values_reach_the_page(tmp_path):
    out = tmp_path / "v.html"
    spec = ROOT / "specs/letterworld/anbcn_param.cra"
    assert main(["view", str(spec), "--param", "N=2", "--out", str(out)]) == 0
    assert "params N = 2" in out.read_text()


def test_view_imports_stay_light():
    """`cra view` needs lark and numpy only: no torch, gymnasium, matplotlib or IPython."""
    code = ("import sys\nfrom cra_lang.cli.main import main\n"
            f"main(['view', {str(ANBCN)!r}, '--out', '-'])\n"
            "print('HEAVY', [m for m in ('torch', 'gymnasium', 'matplotlib', 'IPython', "
            "'tensorboard') if m in sys.modules], file=sys.stderr)\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                       check=True)
    assert "HEAVY []" in r.stderr


def test_a_machine_too_large_to_draw_is_one_line(tmp_path, capsys):
    rm = tmp_path / "rm.cra"
    assert main(["analyze", str(ANBCN), "--horizon", "100", "--no-code",
                 "--emulate-rm", str(rm)]) == 0
    capsys.readouterr()
    assert main(["view", str(rm), "--out", str(tmp_path / "v.html")]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "a drawing shows at most 200" in err
    assert err.count("\n") == 1 and not (tmp_path / "v.html").exists()
