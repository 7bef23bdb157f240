"""`cra import-rm`: exit codes, messages, and never a written spec that `cra check` rejects."""

from __future__ import annotations

from pathlib import Path

import pytest

from cra_lang.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
OFFICE = ROOT / "specs" / "officeworld"
T1 = "specs/officeworld/rm/t1.txt"  # repo-relative: the header names the file as given

ZERO_REWARD_TERMINAL = ("0\n[1]\n(0,0,'a',ConstantRewardFunction(0))\n"
                        "(0,1,'b',ConstantRewardFunction(0))\n")  # issue 10 item 6
UNREACHABLE_TERMINAL = ("0\n[2]\n(0,0,'a',ConstantRewardFunction(0))\n"
                        "(1,2,'b',ConstantRewardFunction(1))\n")
NO_TERMINAL = "0\n[]\n(0,0,'a',ConstantRewardFunction(1))\n"


@pytest.fixture(autouse=True)
def _repo_root(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)


def _import(tmp_path: Path, text: str | bytes, *flags: str) -> tuple[int, Path]:
    src = tmp_path / "rm.txt"
    if isinstance(text, bytes):
        src.write_bytes(text)
    else:
        src.write_text(text, encoding="utf-8")
    out = tmp_path / "out.cra"
    return main(["import-rm", str(src), "-o", str(out), *flags]), out


def test_writes_the_golden_office_spec(tmp_path: Path) -> None:
    out = tmp_path / "t1.cra"
    assert main(["import-rm", T1, "-o", str(out), "--propositions", "abcdefgn", "--exclusive",
                 "--horizon", "1000", "--name", "rm_t1_coffee"]) == 0
    assert out.read_text() == (OFFICE / "rm_t1_coffee.cra").read_text()


def test_stdout_and_io_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["import-rm", T1]) == 0
    assert "machine t1\n" in capsys.readouterr().out
    assert main(["import-rm", str(ROOT / "tests/data/rm/duplicate.txt")]) == 1
    assert "error: duplicate transition" in capsys.readouterr().err
    assert main(["import-rm", str(tmp_path / "missing.txt")]) == 2
    assert "No such file" in capsys.readouterr().err
    assert main(["import-rm", T1, "-o", str(tmp_path / "no" / "dir" / "x.cra")]) == 2
    assert capsys.readouterr().err.count("\n") == 1


TRUE_ONLY_NO_TERMINAL = "0\n[]\n(0,0,'True',ConstantRewardFunction(1))\n"


@pytest.mark.parametrize(("text", "why"), [
    (ZERO_REWARD_TERMINAL, "no transition that can fire enters a terminal state with a "
                           "positive reward"),
    (NO_TERMINAL, "the RM has no terminal state"),
    (UNREACHABLE_TERMINAL, "the terminal states entered with a positive reward cannot be "
                           "reached from the initial state 0"),
    (TRUE_ONLY_NO_TERMINAL, "the RM has no terminal state"),
])
def test_continuing_tasks_import_as_continuing_specs_that_check(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str, why: str) -> None:
    """Theorem 4: every RM is a CRA, continuing ones too (Definition 1: F may be empty)."""
    rc, out = _import(tmp_path, text)
    err = capsys.readouterr().err
    assert rc == 0
    assert f"rm.txt: note: imported as a continuing task ({why})" in err
    spec = out.read_text(encoding="utf-8")
    assert "\ncontinuing\n" in spec
    assert main(["check", str(out)]) == 0
    assert main(["fmt", "--check", str(out)]) == 0  # written in `cra fmt`'s layout
    assert main(["compile", str(out), "--emit", "json", "-o", str(tmp_path / "m.json")]) == 0
    assert '"continuing": true' in (tmp_path / "m.json").read_text()


def test_a_terminating_rm_gets_no_continuing_note(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    assert _import(tmp_path, (ROOT / T1).read_text())[0] == 0
    assert "continuing" not in capsys.readouterr().err
    assert "continuing" not in (tmp_path / "out.cra").read_text()


def test_true_only_formula_imports_to_a_spec_that_checks(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, out = _import(tmp_path, "0\n[1]\n(0,1,'True',ConstantRewardFunction(1))\n")
    assert rc == 0
    assert "propositions" not in out.read_text()  # none used: no empty declaration
    assert "u0 -> u1 on true reward 1" in out.read_text()
    assert main(["check", str(out)]) == 0


def test_non_finite_reward_is_a_located_error(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    rc, out = _import(tmp_path, "0\n[1]\n(0,1,'a',ConstantRewardFunction(1e400))\n")
    err = capsys.readouterr().err
    assert rc == 1 and not out.exists()
    assert "rm.txt:3:33: error: reward 1e400 is too large" in err
    assert "inf" not in err


def test_non_utf8_file_is_a_located_error(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    rc, out = _import(tmp_path, b"0\n[1]\n(0,1,'\xff',ConstantRewardFunction(1))\n")
    err = capsys.readouterr().err
    assert rc == 1 and not out.exists()
    assert err.splitlines() == [f"{tmp_path / 'rm.txt'}:3:7: error: not UTF-8 text: byte 0xff "
                                "cannot be decoded (save the file as UTF-8)"]


@pytest.mark.parametrize(("flags", "message"), [
    (["--name", "my machine"], "--name 'my machine': a name is a letter or '_' followed by"),
    (["--name", "states"], "--name 'states': 'states' is a reserved word"),
    (["--name", "9lives"], "--name '9lives': a name is a letter"),
    (["--horizon", "0"], "--horizon 0: the horizon must be a positive number of steps"),
    (["--horizon", "-1"], "--horizon -1: the horizon must be a positive number of steps"),
    (["--horizon", "ten"], "--horizon 'ten': not an integer"),
])
def test_bad_name_or_horizon_is_one_line_exit_2(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], flags: list[str],
        message: str) -> None:
    rc, out = _import(tmp_path, (OFFICE / "rm" / "t1.txt").read_text(), *flags)
    err = capsys.readouterr().err
    assert rc == 2 and not out.exists()
    assert err.splitlines() == [f"cra import-rm: error: {err.split('error: ', 1)[1].strip()}"]
    assert message in err


def test_good_name_and_horizon_are_written(tmp_path: Path) -> None:
    rc, out = _import(tmp_path, (OFFICE / "rm" / "t1.txt").read_text(), "--name", "coffee_2",
                      "--horizon", "7")
    assert rc == 0
    assert "machine coffee_2\nhorizon 7\n" in out.read_text()
    assert main(["check", str(out)]) == 0


@pytest.mark.slow
def test_a_3000_disjunct_formula_is_written_checked_or_refused(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 10: an imported RM with a 3,000-disjunct formula.  Never an internal error."""
    formula = "|".join("a&!b" if i % 2 else "b&!c" for i in range(3000))
    rc, out = _import(tmp_path, f"0\n[1]\n(0,1,'{formula}',ConstantRewardFunction(1))\n")
    if rc == 0:
        assert main(["check", str(out)]) == 0
    else:
        assert rc == 1 and not out.exists()
        assert "`cra check` cannot check the imported spec yet" in capsys.readouterr().err
