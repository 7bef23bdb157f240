"""Compositions through the command line: every tool takes a composed spec unchanged.

`cra diff` against hand-written equivalents (specs/compose/hand) is the check that the product
construction means what docs/language.md "Composition" says.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cra_lang.cli.main import main
from tests.rl.tabular.corridor import ENV_ID

ROOT = Path(__file__).resolve().parents[2]
COMPOSE = ROOT / "specs" / "compose"
EQUIVALENTS = ["coffee_and_mail", "coffee_or_mail", "errands", "anbcn_then_bb"]


@pytest.mark.parametrize("name", EQUIVALENTS)
def test_diff_against_the_hand_written_equivalent(name, capsys):
    code = main(["diff", str(COMPOSE / f"{name}.cra"), str(COMPOSE / "hand" / f"{name}.cra"),
                 "--horizon", "14", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["equivalent"], out


def test_diff_tells_the_operators_apart(capsys):
    code = main(["diff", str(COMPOSE / "coffee_and_mail.cra"),
                 str(COMPOSE / "hand" / "coffee_or_mail.cra"), "--horizon", "5", "--json"])
    out = json.loads(capsys.readouterr().out)
    assert code == 1 and out["difference"]["trace"] in ("e", "f")


def test_check_prints_the_size_report(capsys):
    assert main(["check", str(COMPOSE / "errands.cra")]) == 0
    out = capsys.readouterr().out
    assert "errands.cra: ok (6 states, 13 transitions)" in out
    assert "composition errands = (coffee and mail) then office" in out
    assert "part coffee" in out and "product" in out and "product states explored" in out


def test_check_json_carries_the_report(capsys):
    assert main(["check", "--format", "json", str(COMPOSE / "anbcn_then_bb.cra")]) == 0
    data = json.loads(capsys.readouterr().out)
    comp = data["composition"]
    assert comp["states"] == 5 and comp["counters"] == 2
    assert [p["alias"] for p in comp["parts"]] == ["anbcn", "bb"]


def test_compile_summary_and_json(capsys):
    assert main(["compile", str(COMPOSE / "coffee_and_mail.cra")]) == 0
    out = capsys.readouterr().out
    assert "machine coffee_and_mail" in out and "composition coffee_and_mail" in out
    assert main(["compile", str(COMPOSE / "coffee_and_mail.cra"), "--emit", "json"]) == 0
    cap = capsys.readouterr()
    assert json.loads(cap.out)["name"] == "coffee_and_mail"  # the report does not spoil it
    assert "composition coffee_and_mail" in cap.err


def test_emit_cra_prints_a_spec_that_checks_and_is_equivalent(tmp_path, capsys):
    printed = tmp_path / "printed.cra"
    assert main(["compile", str(COMPOSE / "anbcn_then_bb.cra"), "--emit", "cra",
                 "-o", str(printed)]) == 0
    assert "import" not in printed.read_text(encoding="utf-8")
    assert main(["check", "--werror", str(printed)]) == 0
    assert main(["diff", str(printed), str(COMPOSE / "hand" / "anbcn_then_bb.cra"),
                 "--horizon", "14"]) == 0


def test_simulate_and_analyze_take_a_composition(capsys):
    assert main(["simulate", str(COMPOSE / "errands.cra"), "--trace", "f e - g", "--json"]) == 0
    steps = json.loads(capsys.readouterr().out)
    text = json.dumps(steps)
    assert "done" in text
    assert main(["analyze", str(COMPOSE / "errands.cra"), "--json", "--no-code"]) == 0
    assert json.loads(capsys.readouterr().out)


def test_train_takes_a_composition(tmp_path, capsys):
    for name, prop, reward in (("see_a", "a", ""), ("see_g", "g", " reward 1")):
        (tmp_path / f"{name}.cra").write_text(
            f"machine {name}\nhorizon 15\npropositions a, g exclusive\nstates u\nstart u\n"
            f"accept done\nu -> done on {prop}{reward}\nu -> u otherwise\n", encoding="utf-8")
    spec = tmp_path / "a_then_g.cra"
    spec.write_text('import "see_a.cra" as a\nimport "see_g.cra" as g\n'
                    "machine a_then_g = a then g\n", encoding="utf-8")
    out = tmp_path / "o"
    code = main(["train", str(spec), "--env", ENV_ID, "--algo", "ql", "--steps", "600",
                 "--seeds", "1", "--eval-every", "300", "--quiet", "--workers", "1",
                 "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    assert any(out.rglob("*.json"))


def test_no_import_path_reaches_emitted_code(tmp_path, capsys):
    """Import paths are only opened for reading; the emitted Python never contains them."""
    odd = "x'); import os; ('.cra"
    (tmp_path / odd).write_text((COMPOSE / "coffee.cra").read_text(encoding="utf-8"),
                                encoding="utf-8")
    spec = tmp_path / "main.cra"
    spec.write_text(f'import "{odd}" as c\nmachine solo = c\n', encoding="utf-8")
    assert main(["compile", str(spec), "--emit", "python"]) == 0
    code = capsys.readouterr().out
    assert "import os" not in code and str(tmp_path) not in code


def test_a_bad_import_is_one_located_error_exit_1(tmp_path, capsys):
    spec = tmp_path / "main.cra"
    spec.write_text('import "missing.cra" as m\nmachine solo = m\n', encoding="utf-8")
    for cmd in (["check"], ["compile"], ["simulate", "--trace", "-"]):
        args = [cmd[0], str(spec), *cmd[1:]]
        assert main(args) == 1
        err = capsys.readouterr().err
        assert err.startswith(f"{spec}:1:8: error: cannot import 'missing.cra'")
        assert "Traceback" not in err


def test_the_editor_server_reports_what_cra_check_does():
    """`cra lsp` diagnostics of a composition are its product's; a part's error is shown at
    the import that brought it in."""
    from cra_lang.lsp.language import diagnostics

    path = str(COMPOSE / "errands.cra")
    spec, diags = diagnostics((COMPOSE / "errands.cra").read_text(encoding="utf-8"), path)
    assert spec is not None and spec.composition is not None and diags == []
    broken = ROOT / "tests/golden/diagnostics/compose_part_has_error.cra"
    _, diags = diagnostics(broken.read_text(encoding="utf-8"), str(broken))
    (d,) = diags
    assert d.location.file == str(broken) and d.location.line == 1
    assert "unknown state 'dne'" in d.message and "broken_part.cra:7:7" in d.message
