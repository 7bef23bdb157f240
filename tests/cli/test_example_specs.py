"""The shipped continuing-task and parametrised examples check, compile and train a few steps."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from cra_lang.cli.main import main

ROOT = Path(__file__).resolve().parents[2]
PATROL = str(ROOT / "specs" / "officeworld" / "patrol_continuing.cra")
ANBCN = str(ROOT / "specs" / "letterworld" / "anbcn_param.cra")


@pytest.mark.parametrize("spec", [PATROL, ANBCN])
def test_checks_and_compiles(spec, capsys):
    assert main(["check", "--werror", spec]) == 0
    assert ": ok (" in capsys.readouterr().out
    assert main(["compile", spec, "--emit", "json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["continuing"] is (spec == PATROL)
    assert d["params"] == ({} if spec == PATROL else {"N": 3})


def test_patrol_counts_laps(capsys):
    assert main(["simulate", PATROL, "--trace", "a b c d a b c"]) == 0
    assert "return 1 (continuing task: no success yet; success when the return >= 2)" in \
        capsys.readouterr().out
    assert main(["simulate", PATROL, "--trace", "a b c d a - b c d"]) == 0
    assert "return 2 (continuing task: success" in capsys.readouterr().out


@pytest.mark.slow
def test_patrol_trains(tmp_path, capsys):
    assert main(["train", PATROL, "--env", "OfficeWorld-v0", "--algo", "cql,hrm",
                 "--steps", "400", "--seeds", "1", "--eval-every", "200", "--eval-episodes",
                 "1", "--quiet", "--out", str(tmp_path / "o")]) == 0
    curve = json.loads((tmp_path / "o" / "cql" / "seed_0.json").read_text())
    assert len(curve["success"]) == 3 and curve["eval_length"][-1] > 0


def test_anbcn_param_sweep_trains(tmp_path, capsys):
    assert main(["train", ANBCN, "--env", "LetterWorld-v0", "--algo", "cql",
                 "--param", "N=1,2", "--env-arg", "n_min={N}", "--env-arg", "n_max={N}",
                 "--steps", "400", "--seeds", "1", "--eval-every", "200", "--quiet",
                 "--out", str(tmp_path / "o")]) == 0
    for n in (1, 2):
        cfg = json.loads((tmp_path / "o" / f"N={n}" / "config.json").read_text())
        assert cfg["params"] == {"N": n} and cfg["env_kwargs"] == {"n_min": n, "n_max": n}
    assert (tmp_path / "o" / "sweep.csv").read_text().startswith("N,algo,")
