"""`cra fmt`: in place and atomic, `--check` with a diff, `-` for stdin, folders, exit codes."""

from __future__ import annotations

import io
import os
import subprocess
import sys
from pathlib import Path

import pytest

from cra_lang.cli import fmt as fmt_cli
from cra_lang.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
UGLY = "machine  m\nstates s0 start s0 accept done\ns0->done on true # go\n"
PRETTY = "machine m\n\nstates s0\nstart s0\naccept done\n\ns0 -> done on true  # go\n"


def test_shipped_specs_are_formatted(capsys):
    """The CI check: every spec under specs/ is in canonical form."""
    assert main(["fmt", "--check", str(ROOT / "specs")]) == 0, capsys.readouterr().out


def test_rewrites_in_place_and_keeps_the_mode(tmp_path, capsys):
    path = tmp_path / "a.cra"
    path.write_text(UGLY)
    path.chmod(0o640)
    assert main(["fmt", str(path)]) == 0
    assert path.read_text() == PRETTY
    assert path.stat().st_mode & 0o777 == 0o640
    assert f"reformatted {path}" in capsys.readouterr().err
    assert [p.name for p in tmp_path.iterdir()] == ["a.cra"]  # no temporary file left
    assert main(["fmt", str(path)]) == 0  # already formatted: untouched
    assert "reformatted" not in capsys.readouterr().err


def test_a_link_keeps_being_a_link(tmp_path):
    target = tmp_path / "real.cra"
    target.write_text(UGLY)
    link = tmp_path / "link.cra"
    link.symlink_to(target)
    assert main(["fmt", str(link)]) == 0
    assert link.is_symlink() and target.read_text() == PRETTY


def test_a_syntax_error_is_reported_and_the_file_left_alone(tmp_path, capsys):
    bad = tmp_path / "bad.cra"
    bad.write_text("states s0\ns0 -> ] on a\n")
    good = tmp_path / "good.cra"
    good.write_text(UGLY)
    assert main(["fmt", str(bad), str(good)]) == 1
    err = capsys.readouterr().err
    assert f"{bad}:2:7: error: syntax error" in err and "Traceback" not in err
    assert bad.read_text() == "states s0\ns0 -> ] on a\n"
    assert good.read_text() == PRETTY  # the other files are still formatted


def test_a_spec_that_cannot_be_printed_unchanged_is_left_alone(tmp_path, capsys):
    path = tmp_path / "dup.cra"
    path.write_text("machine a\nmachine b\n")
    assert main(["fmt", str(path)]) == 1
    assert f"{path}:2:1: error: cannot format: duplicate 'machine'" in capsys.readouterr().err
    assert path.read_text() == "machine a\nmachine b\n"


def test_a_failed_write_loses_nothing(tmp_path, monkeypatch, capsys):
    path = tmp_path / "a.cra"
    path.write_text(UGLY)

    def fail(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "replace", fail)
    assert main(["fmt", str(path)]) == 1
    assert f"{path}:1:1: error: cannot write the formatted spec: No space left on device" \
        in capsys.readouterr().err
    assert path.read_text() == UGLY
    assert [p.name for p in tmp_path.iterdir()] == ["a.cra"]


def test_check_prints_a_diff_and_writes_nothing(tmp_path, capsys):
    path = tmp_path / "a.cra"
    path.write_text(UGLY)
    assert main(["fmt", "--check", str(path)]) == 1
    out = capsys.readouterr()
    assert out.out.startswith(f"--- a/{str(path).lstrip('/')}\n+++ b/")
    assert "\n-s0->done on true # go\n" in out.out
    assert "\n+s0 -> done on true  # go\n" in out.out
    assert "1 of 1 file(s) not formatted" in out.err
    assert path.read_text() == UGLY
    path.write_text(PRETTY)
    assert main(["fmt", "--check", str(path)]) == 0
    assert capsys.readouterr().out == ""


def test_a_folder_means_its_spec_files(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "b.cra").write_text(UGLY)
    (tmp_path / "notes.txt").write_text("not a spec")
    assert list(fmt_cli.spec_files([str(tmp_path)])) == [str(tmp_path / "sub" / "b.cra")]
    assert main(["fmt", str(tmp_path)]) == 0
    assert (tmp_path / "sub" / "b.cra").read_text() == PRETTY


def test_stdin_to_stdout(monkeypatch, capsys):
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(UGLY.encode())))
    assert main(["fmt", "-"]) == 0
    assert capsys.readouterr().out == PRETTY


def test_stdin_check_and_errors(monkeypatch, capsys):
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(b"states ]")))
    assert main(["fmt", "-"]) == 1
    assert "<stdin>:1:8: error: syntax error" in capsys.readouterr().err
    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO(UGLY.encode())))
    assert main(["fmt", "--check", "-"]) == 1
    assert capsys.readouterr().out.startswith("--- a/<stdin>\n+++ b/<stdin>\n")


@pytest.mark.parametrize(("argv", "code", "text"), [
    (["fmt", "no/such.cra"], 1, "no/such.cra:1:1: error: cannot read spec"),
    (["fmt"], 2, "the following arguments are required: FILE"),
])
def test_bad_arguments(argv, code, text, capsys):
    if code == 2:
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 2
    else:
        assert main(argv) == code
    assert text in capsys.readouterr().err


@pytest.mark.slow
def test_through_a_real_process(tmp_path):
    out = subprocess.run([sys.executable, "-m", "cra_lang.cli", "fmt", "-"], input=UGLY,
                         capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert (out.returncode, out.stdout) == (0, PRETTY), out.stderr
