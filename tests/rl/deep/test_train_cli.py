"""`cra train` drives the deep algorithms through the same runner, outputs and summary."""

from __future__ import annotations

import json

import pytest

from cra_lang.cli.main import main
from tests.rl.deep import toy


@pytest.fixture
def spec(tmp_path):
    path = tmp_path / "press3.cra"
    path.write_text(toy.SPEC)
    return path


@pytest.mark.slow
def test_cra_train_runs_a_deep_algorithm_and_learns(spec, tmp_path, capsys):
    out = tmp_path / "run"
    code = main(["train", str(spec), "--env", toy.ENV_ID, "--algo", "cdqn", "--preset", "smoke",
                 "--steps", "1600", "--seeds", "1", "--eval-every", "400",
                 "--eval-episodes", "5", "--workers", "1", "--quiet", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["cdqn"]["runs"] == 1
    curve = json.loads((out / "cdqn" / "seed_0.json").read_text())
    assert curve["family"] == "deep" and curve["steps"][0] == 0
    assert curve["final_success"] >= 0.8  # the counting task is learnt, not just run
    config = json.loads((out / "config.json").read_text())
    assert config["hypers"]["cdqn"]["beta"] == 2  # the smoke preset's β


def test_deep_preset_with_tabular_algo_is_refused(spec, tmp_path, capsys):
    code = main(["train", str(spec), "--env", toy.ENV_ID, "--algo", "cql", "--preset", "smoke",
                 "--out", str(tmp_path / "x")])
    assert code != 0
    assert "deep preset" in capsys.readouterr().err


def test_tabular_algo_on_a_continuous_env_is_refused(spec, tmp_path, capsys):
    code = main(["train", str(spec), "--env", toy.ENV_ID, "--algo", "cql", "--steps", "10",
                 "--out", str(tmp_path / "y"), "--quiet"])
    assert code == 1
    assert "continuous observation space" in capsys.readouterr().err
