"""Experiment runner: determinism, resume, atomic writes, bad input, Ray backend."""

from __future__ import annotations

import json
import os

import pytest

from cra_lang.cli.main import main
from cra_lang.experiments.backends import run_experiment
from cra_lang.experiments.config import ExperimentConfig, ExperimentError, merge_configs
from cra_lang.experiments.results import atomic_write_json
from cra_lang.experiments.run import train_run
from cra_lang.rl.evaluation import area_under_curve, steps_to_optimal, steps_to_solve
from tests.rl.tabular.corridor import ENV_ID, SPEC
from tests.rl.tabular.test_learning import HYPER


def cfg(algos=("ql", "cql"), seeds=2, steps=1500) -> ExperimentConfig:
    return ExperimentConfig("corridor.cra", SPEC, ENV_ID, tuple(algos), "test",
                            {a: HYPER.to_dict() for a in algos}, steps, seeds,
                            eval_every=500, eval_episodes=2)


def _strip(curve):
    return {k: v for k, v in curve.items() if k not in ("wall", "wall_time", "steps_per_second")}


def test_same_seed_same_curve():
    c = cfg()
    assert _strip(train_run(c, "cql", 5)) == _strip(train_run(c, "cql", 5))


def test_steps_to_solve_and_auc():
    steps = [0, 10, 20, 30, 40]
    assert steps_to_solve(steps, [0, 1, 0, 1, 1]) == 30  # must keep succeeding
    assert steps_to_solve(steps, [0, 1, 1, 1, 0]) is None
    assert steps_to_solve(steps, [1, 1, 1, 1, 1]) == 0
    assert area_under_curve([0, 10], [0.0, 1.0]) == pytest.approx(0.5)


def test_steps_to_optimal_needs_success_and_the_optimal_length():
    steps = [0, 10, 20, 30]
    # solved from 10, but optimal (length 15) only from 30; None = no successful episode
    assert steps_to_optimal(steps, [0, 1, 1, 1], [None, 40, 15, 15], 15) == 20
    assert steps_to_optimal(steps, [0, 1, 1, 1], [None, 15, 16, 15], 15) == 30
    assert steps_to_optimal(steps, [1, 1, 1, 0.5], [15, 15, 15, 15], 15) is None
    assert steps_to_optimal(steps, [1, 1, 1, 1], [15, 15, 15, 17], 15) is None


def test_run_resume_and_summary(tmp_path):
    out = tmp_path / "exp"
    summ = run_experiment(cfg(), out, workers=1, show_progress=False)
    assert set(summ) == {"ql", "cql"} and summ["cql"]["runs"] == 2
    assert json.loads((out / "cql" / "summary.json").read_text())["final_success"]["n"] == 2
    keep = out / "ql" / "seed_0.json"
    before = keep.stat().st_mtime_ns
    (out / "cql" / "seed_1.json").unlink()  # as if killed during that run
    run_experiment(cfg(), out, workers=1, resume=True, show_progress=False)
    assert (out / "cql" / "seed_1.json").exists()
    assert keep.stat().st_mtime_ns == before  # finished runs are not redone


def test_atomic_write_keeps_the_old_file_on_failure(tmp_path):
    path = tmp_path / "c.json"
    atomic_write_json(path, {"v": 1})

    with pytest.raises(TypeError):
        atomic_write_json(path, {"v": object()})
    assert json.loads(path.read_text()) == {"v": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["c.json"]  # no temp file left


def _train(tmp_path, *extra, spec=None):
    spec_path = tmp_path / "t.cra"
    spec_path.write_text(spec or SPEC)
    return main(["train", str(spec_path), "--env", ENV_ID, "--steps", "600", "--seeds", "1",
                 "--eval-every", "300", "--quiet", "--workers", "1",
                 "--out", str(tmp_path / "o"), *extra])


@pytest.mark.parametrize("extra, message", [
    (["--algo", "sarsa"], "unknown algorithm 'sarsa'"),
    (["--algo", "ql", "--preset", "fast"], "unknown preset 'fast'"),
    (["--algo", "ql", "--env", "NoSuchEnv-v0"], "unknown environment"),
    (["--algo", "ql", "--set", "nope=1"], "known hyperparameter"),
])
def test_bad_input_gives_one_clear_line(tmp_path, capsys, extra, message):
    assert _train(tmp_path, *extra) in (1, 2)
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "o" / "config.json").exists()


def test_spec_propositions_the_env_lacks(tmp_path, capsys):
    assert _train(tmp_path, "--algo", "ql", spec=SPEC.replace("a, g", "a, g, z")) == 1
    assert "never reports" in capsys.readouterr().err


def test_another_experiments_directory_is_not_overwritten(tmp_path, capsys):
    assert _train(tmp_path, "--algo", "ql") == 0
    cfg_file = tmp_path / "o" / "config.json"
    before = cfg_file.read_bytes()
    for extra in (["--steps", "900"], ["--set", "lr=0.3"]):  # steps; ql's hyperparameters
        assert _train(tmp_path, "--algo", "ql", "--resume", *extra) == 1
        assert "another experiment" in capsys.readouterr().err
        assert cfg_file.read_bytes() == before
    assert _train(tmp_path, "--algo", "ql") == 1  # same experiment without --resume
    assert "--resume" in capsys.readouterr().err
    assert _train(tmp_path, "--algo", "ql", "--resume") == 0


def test_resume_extends_an_experiment_by_algorithms_and_seeds(tmp_path):
    assert _train(tmp_path, "--algo", "ql") == 0
    out = tmp_path / "o"
    ql_curve = (out / "ql" / "seed_0.json").read_bytes()
    assert _train(tmp_path, "--algo", "cql", "--seeds", "2", "--resume") == 0
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["algos"] == ["ql", "cql"] and cfg["seeds"] == 2
    assert (out / "ql" / "seed_0.json").read_bytes() == ql_curve  # reused, not rerun
    assert not (out / "ql" / "seed_1.json").exists()  # only this call's runs are run
    summary = json.loads((out / "summary.json").read_text())
    assert summary["ql"]["runs"] == 1 and summary["cql"]["runs"] == 2


def test_resume_accepts_a_reformatted_spec_but_not_a_changed_one():
    old = cfg(("ql",))
    spaced = old.spec_text.replace(" -> ", "   ->  ")  # the same spec, laid out differently
    assert spaced != old.spec_text
    merged = merge_configs(old, ExperimentConfig(**{**old.__dict__, "spec_text": spaced}))
    assert merged.spec_text == old.spec_text  # the experiment keeps the text it ran on
    changed = old.spec_text.replace("reward 1", "reward 2", 1)
    assert changed != old.spec_text
    with pytest.raises(ExperimentError, match="spec_text"):
        merge_configs(old, ExperimentConfig(**{**old.__dict__, "spec_text": changed}))


def test_plot_writes_a_figure(tmp_path):
    assert _train(tmp_path, "--algo", "ql") == 0
    assert main(["plot", str(tmp_path / "o"), "--out", str(tmp_path / "f.png")]) == 0
    assert (tmp_path / "f.png").stat().st_size > 1000
    assert main(["plot", str(tmp_path), "--out", str(tmp_path / "g.png")]) == 1


@pytest.mark.slow
def test_ray_backend_runs_locally(tmp_path):
    pytest.importorskip("ray")
    os.environ.setdefault("RAY_DEDUP_LOGS", "0")
    summ = run_experiment(cfg(("ql",), seeds=2, steps=600), tmp_path / "r", backend="ray",
                          show_progress=False)
    assert summ["ql"]["runs"] == 2
