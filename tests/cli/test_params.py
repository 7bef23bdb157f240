"""`--param NAME=VALUE` on check, compile, simulate, analyze and train; `cra train` sweeps."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from cra_lang.cli.main import main
from tests.rl.tabular.corridor import ENV_ID

ROOT = Path(__file__).resolve().parents[2]
ANBCN = str(ROOT / "specs" / "letterworld" / "anbcn_param.cra")

CORRIDOR = """\
machine a_then_g
param H = 30 in 10..100
param R = 1
horizon H
propositions a, g exclusive
counters n
states u0, u1
start u0
accept done
reject fail
u0 -> u1   on a do n += 1
u0 -> fail on g
u0 -> u0   otherwise
u1 -> done on g and n != 0 reward R
u1 -> u1   otherwise
"""


def _main(argv: list[str]) -> int:
    """main's exit code; argparse's usage errors exit through SystemExit."""
    try:
        return main(argv)
    except SystemExit as err:
        return int(err.code or 0)


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err and "internal error" not in err, err
    return lines[0]


@pytest.mark.parametrize("command", [
    ["check"], ["compile"], ["simulate", "--trace", "A B C -"], ["analyze", "--horizon", "5"],
])
def test_every_command_takes_param(command, capsys):
    assert main([command[0], ANBCN, *command[1:], "--param", "N=1"]) == 0
    capsys.readouterr()


@pytest.mark.parametrize(("flag", "code", "message"), [
    ("M=1", 2, "cra: error: --param M: the spec"),
    ("N=x", 2, "'x' is not an integer"),
    ("N=1,2", 2, "one value per parameter here"),
    ("N", 2, "expected NAME=INTEGER"),
    ("N=11", 1, "anbcn_param.cra:9:7: error: parameter 'N' = 11 is outside its range 1..10"),
])
def test_bad_params(flag, code, message, capsys):
    assert _main(["check", ANBCN, "--param", flag]) == code
    err = capsys.readouterr().err
    assert message in err
    if code == 2:
        assert "Traceback" not in err and "internal error" not in err


def test_the_same_name_twice_is_a_usage_error(capsys):
    assert main(["compile", ANBCN, "--param", "N=1", "--param", "N=2"]) == 2
    assert "given twice" in _one_line(capsys.readouterr().err)


def test_compile_json_records_the_values_used(capsys):
    assert main(["compile", ANBCN, "--emit", "json", "--param", "N=4"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["params"] == {"N": 4}
    assert [c["initial"] for c in d["counters"]] == [4, 4]
    assert main(["compile", ANBCN, "--emit", "json"]) == 0
    assert json.loads(capsys.readouterr().out)["params"] == {"N": 3}  # the default


def test_simulate_follows_the_param(capsys):
    assert main(["simulate", ANBCN, "--param", "N=2", "--trace", "A A B C C -"]) == 0
    assert "accept" in capsys.readouterr().out.splitlines()[-2]
    assert main(["simulate", ANBCN, "--param", "N=3", "--trace", "A A B C C -"]) == 0
    assert "reject" in capsys.readouterr().out


def _train(tmp_path: Path, *extra: str) -> int:
    spec = tmp_path / "c.cra"
    spec.write_text(CORRIDOR)
    return main(["train", str(spec), "--env", ENV_ID, "--algo", "ql,cql", "--steps", "600",
                 "--seeds", "1", "--eval-every", "300", "--quiet", "--workers", "1",
                 "--out", str(tmp_path / "o"), *extra])


def test_train_sweep_is_one_study(tmp_path, capsys):
    assert _train(tmp_path, "--param", "R=1,2", "--param", "H=20") == 0
    out = capsys.readouterr().out
    assert "sweep summary in" in out
    o = tmp_path / "o"
    for point in ("R=1,H=20", "R=2,H=20"):
        cfg = json.loads((o / point / "config.json").read_text())
        assert cfg["params"]["H"] == 20 and f"R={cfg['params']['R']}" in point
        assert (o / point / "summary.json").is_file()
    rows = list(csv.DictReader((o / "sweep.csv").open()))
    assert [(r["R"], r["H"], r["algo"]) for r in rows] == [
        ("1", "20", "ql"), ("1", "20", "cql"), ("2", "20", "ql"), ("2", "20", "cql")]
    assert json.loads((o / "sweep.json").read_text())["parameters"] == ["R", "H"]
    # R scales the reward: the same seeds give the same success, twice the return
    curves = [json.loads((o / p / "cql" / "seed_0.json").read_text())
              for p in ("R=1,H=20", "R=2,H=20")]
    assert curves[0]["success"] == curves[1]["success"]
    assert curves[1]["eval_return"] == [2 * r for r in curves[0]["eval_return"]]


def test_train_single_param_and_errors(tmp_path, capsys):
    assert _train(tmp_path, "--param", "H=200") == 1  # out of range: located, before any run
    assert "c.cra:2:7: error: parameter 'H' = 200 is outside its range 10..100" in \
        capsys.readouterr().err
    assert not (tmp_path / "o").exists()
    assert _train(tmp_path, "--param", "Q=1") == 2
    assert "declares no parameter 'Q'" in _one_line(capsys.readouterr().err)
    assert _train(tmp_path, "--param", "H=40") == 0
    assert json.loads((tmp_path / "o" / "config.json").read_text())["params"] == {"H": 40}
    capsys.readouterr()
    assert _train(tmp_path, "--env-arg", "size={Z}") == 2
    assert "declares no parameter 'Z'" in _one_line(capsys.readouterr().err)
