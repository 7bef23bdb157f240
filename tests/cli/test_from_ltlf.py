"""LTLf through the command line: `cra from-ltlf`, and `ltlf` statements and parts through
check, compile, simulate, analyze, diff and fmt (the OfficeWorld tasks written as formulas are
`cra diff`-equivalent to the shipped reward machines)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cra_lang.cli.main import main
from cra_lang.lang.fmt import format_text

ROOT = Path(__file__).resolve().parents[2]
OFFICE = [("office_t1", "rm_t1_coffee"), ("office_t2", "rm_t2_mail"),
          ("office_t3", "rm_t3_coffee_mail"), ("office_t4", "rm_t4_patrol")]


@pytest.fixture(autouse=True)
def _repo_root(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)


def test_from_ltlf_writes_a_spec_that_checks(tmp_path, capsys):
    out = tmp_path / "resp.cra"
    assert main(["from-ltlf", "G (p -> F q)", "-o", str(out), "--horizon", "50"]) == 0
    err = capsys.readouterr().err
    assert "G (p -> F q): goal, 3 states, 4 transitions (minimal DFA of the formula: 3 " in err
    text = out.read_text()
    assert "machine resp" in text and "horizon 50" in text and "propositions p, q" in text
    assert "u0 -> done on not p or q reward 1" in text
    assert main(["check", str(out)]) == 0


def test_from_ltlf_constraint_is_a_continuing_spec(tmp_path, capsys):
    out = tmp_path / "safe.cra"
    assert main(["from-ltlf", "G !n", "--constraint", "--propositions", "a,n", "--exclusive",
                 "--reward", "-1", "-o", str(out)]) == 0
    text = out.read_text()
    assert "continuing" in text and "u0 -> fail on n reward -1" in text
    assert "accept" not in text


@pytest.mark.parametrize("formula, message, column", [
    ("G (p -> ", "unexpected end of the formula", 9),
    ("F (a & b)", "unsatisfiable", 1),
    ("a U U b", "unexpected 'U' in the formula", 5),
    ("p @ q", "unexpected character '@'", 3),
    ("X " * 150 + "a", "nested too deep (151 levels of operators, at most 100)", 1),
    (" & ".join(["F (p"] * 60) + ")" * 60, "nested too deep (120 levels", 1),
])
def test_from_ltlf_refusals_are_located_and_write_nothing(tmp_path, capsys, formula, message,
                                                          column):
    out = tmp_path / "x.cra"
    assert main(["from-ltlf", formula, "--exclusive", "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert f"<ltlf>:1:{column}: error: " in err and message in err
    assert "Traceback" not in err and not out.exists()


def test_from_ltlf_usage_errors(capsys):
    assert main(["from-ltlf", "F a", "--name", "machine"]) == 2
    assert main(["from-ltlf", "F a", "--reward", "inf"]) == 2
    assert "cra from-ltlf: error:" in capsys.readouterr().err


@pytest.mark.parametrize("ours, theirs", OFFICE)
def test_officeworld_tasks_as_ltlf_equal_the_reward_machines(ours, theirs, capsys):
    assert main(["diff", f"specs/ltlf/{ours}.cra", f"specs/officeworld/{theirs}.cra"]) == 0
    assert "same rewards and terminations on every trace" in capsys.readouterr().out


def test_constraint_and_goal_equal_the_hand_written_part(tmp_path, capsys):
    """`ltlf constraint "G !n" and ltlf goal "F f" reward 1` is specs/compose/coffee.cra."""
    spec = tmp_path / "c.cra"
    spec.write_text("propositions a, b, c, d, e, f, g, n exclusive\nhorizon 100\n"
                    'machine coffee = ltlf constraint "G !n" and ltlf goal "F f"\n')
    assert main(["diff", str(spec), "specs/compose/coffee.cra"]) == 0
    assert "same rewards and terminations" in capsys.readouterr().out


def test_simulate_the_counting_example(capsys):
    spec = "specs/ltlf/coffee_for_everyone.cra"
    # two coffees, two deliveries: done with reward 1
    assert main(["simulate", spec, "--trace", "f f - g g", "--json"]) == 0
    steps = json.loads(capsys.readouterr().out)
    last = steps["steps"][-1] if isinstance(steps, dict) else steps[-1]
    assert "done" in json.dumps(last)
    # the mail room after a coffee violates the constraint: fail
    assert main(["simulate", spec, "--trace", "f e g", "--json"]) == 0
    assert "fail" in json.dumps(json.loads(capsys.readouterr().out))


def test_every_command_takes_ltlf_specs(tmp_path, capsys):
    for spec in ("specs/ltlf/office_t3.cra", "specs/ltlf/coffee_for_everyone.cra"):
        assert main(["check", spec]) == 0
        assert main(["compile", spec, "--emit", "json", "-o", str(tmp_path / "m.json")]) == 0
        assert main(["analyze", spec, "--horizon", "20"]) == 0
    capsys.readouterr()


def test_fmt_keeps_the_formula():
    text = ('machine  t # the task\npropositions a,b exclusive\n'
            'ltlf   goal "F (a &  F b)"  reward 2  # pays 2\n')
    out = format_text(text)
    assert 'ltlf goal "F (a &  F b)" reward 2  # pays 2' in out
    assert format_text(out) == out
    comp = ('machine m = (ltlf constraint "G !b" reward -1) and ltlf goal "F a"\n\n'
            'propositions a, b\n')
    assert format_text(comp) == comp
    assert main(["fmt", "--check", "specs/ltlf"]) == 0


@pytest.mark.slow
def test_the_counting_example_trains(tmp_path, capsys):
    """The doc example at a tiny budget: CQL on OfficeWorld learns from the composed spec."""
    assert main(["train", "specs/ltlf/coffee_for_everyone.cra", "--env", "OfficeWorld-v0",
                 "--algo", "cql", "--preset", "reward-machines", "--steps", "20000",
                 "--seeds", "1", "--eval-every", "5000", "--eval-episodes", "1", "--quiet",
                 "--out", str(tmp_path / "o")]) == 0
    curve = json.loads((tmp_path / "o" / "cql" / "seed_0.json").read_text())
    assert curve["success"][-1] == 1.0
