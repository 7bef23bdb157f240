"""`cra train --env ANY_GYM_ID --labels MODULE:FUNCTION`: a gymnasium env this project does not
ship, trained on with only a labelling function and a spec (docs/own_environment.md)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from cra_lang.cli.main import main

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "own_env"
BAD = '''
def labels(obs, action, next_obs, info):
    return {"west", "nowhere"} if int(next_obs) == 0 else set()
'''


@pytest.fixture()
def workdir(tmp_path, monkeypatch) -> Path:
    """The example's files in a fresh directory, which is the working directory."""
    for name in ("cliff_laps.cra", "cliff_labels.py"):
        shutil.copy(EXAMPLE / name, tmp_path / name)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _train(*extra: str) -> int:
    return main(["train", "cliff_laps.cra", "--env", "CliffWalking-v1", "--algo", "cql",
                 "--steps", "1500", "--seeds", "2", "--eval-every", "500",
                 "--eval-episodes", "1", "--quiet", "--workers", "1", "--out", "o", *extra])


def test_trains_end_to_end_on_an_unshipped_env(workdir: Path) -> None:
    assert _train("--labels", "cliff_labels:labels", "--set", "lr=0.5") == 0
    config = json.loads((workdir / "o" / "config.json").read_text())
    assert config["env_id"] == "LabelledGym-v0"
    assert config["env_kwargs"] == {"env": "CliffWalking-v1", "labels": "cliff_labels:labels",
                                    "propositions": ["west", "east", "goal"], "exclusive": True,
                                    "max_steps": 200}  # the spec's horizon: CliffWalking has none
    summary = json.loads((workdir / "o" / "summary.json").read_text())
    assert summary["cql"]["runs"] == 2


@pytest.mark.parametrize("ref, message", [
    ("cliff_labels", "is not MODULE:FUNCTION"),
    ("no_such_module_xyz:labels", "cannot import 'no_such_module_xyz'"),
    ("cliff_labels:nothing", "has no attribute 'nothing'"),
])
def test_a_bad_reference_is_one_line_and_exit_2(workdir, capsys, ref, message) -> None:
    assert _train("--labels", ref) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err and "Traceback" not in err


def test_a_faulty_function_fails_before_training(workdir, capsys) -> None:
    (workdir / "bad_labels.py").write_text(BAD)
    assert _train("--labels", "bad_labels:labels") == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    assert "undeclared proposition(s) nowhere at step" in err and "while probing" in err
    assert not (workdir / "o" / "cql").exists()
