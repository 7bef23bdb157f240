"""`cra COMMAND ...` builds the parser of COMMAND alone (cli/main.py `build_parser(command)`):
the same reading of every argument list, and `cra check` imports no other subcommand."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from cra_lang.cli.main import COMMANDS, _command, build_parser

ROOT = Path(__file__).resolve().parents[2]

ARGVS = [
    ["check", "a.cra", "b.cra", "--format", "json", "--werror"],
    ["check", "a.cra", "--param", "N=3"],
    ["compile", "specs/letterworld/anbcn.cra", "--emit", "dot"],
    ["import-rm", "x.txt", "-o", "y.cra"],
    ["fmt", "a.cra"],
]


@pytest.mark.parametrize("argv", ARGVS, ids=lambda a: a[0])
def test_one_subcommand_parser_reads_as_the_whole_one(argv: list[str]) -> None:
    whole = vars(build_parser().parse_args(argv))
    one = vars(build_parser(_command(argv)).parse_args(argv))
    assert one == whole


@pytest.mark.parametrize("argv", [["check"], ["check", "a", "--bogus"], ["compile", "--emit"]])
def test_usage_errors_read_the_same(argv: list[str], capsys) -> None:
    texts = []
    for parser in (build_parser(), build_parser(_command(argv))):
        with pytest.raises(SystemExit) as e:
            parser.parse_args(argv)
        assert e.value.code == 2
        texts.append(capsys.readouterr().err)
    assert texts[0] == texts[1]


def test_only_a_command_name_selects_one_parser() -> None:
    assert _command(["import-rm", "x"]) == "import_rm"
    assert _command(["--help"]) is None and _command([]) is None and _command(["chek"]) is None
    assert set(COMMANDS) >= {"check", "compile"}


def test_cra_check_imports_no_other_subcommand_and_no_lark() -> None:
    code = ("import sys\nfrom cra_lang.cli.main import main\n"
            "main(['check', 'specs/letterworld/anbcn.cra'])\n"
            "print(sorted(m for m in sys.modules if m.startswith('cra_lang.cli.')\n"
            "             or m.startswith('cra_lang.rl') or m.split('.')[0] == 'lark'))\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                         check=True).stdout.splitlines()[-1]
    assert out == "['cra_lang.cli.check', 'cra_lang.cli.main', 'cra_lang.cli.params']"
