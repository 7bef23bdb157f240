"""The new user's task of issue 30, end to end: FrozenLake-v1, corner x3 then the goal, with
a labelling module of the user's own (examples/frozen_lake, docs/first_task.md)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from cra_lang.cli.main import main

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "frozen_lake"


@pytest.fixture()
def lake(tmp_path, monkeypatch) -> Path:
    """The example's files in a fresh working directory."""
    for name in ("corners.cra", "lake_labels.py"):
        shutil.copy(EXAMPLE / name, tmp_path / name)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _train(*extra: str) -> int:
    return main(["train", "corners.cra", "--env", "FrozenLake-v1", "--labels",
                 "lake_labels:labels", "--algo", "cql", "--steps", "400", "--seeds", "1",
                 "--eval-every", "200", "--eval-episodes", "1", "--quiet", "--workers", "1",
                 "--out", "o", *extra])


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


def test_is_slippery_false_written_the_natural_way_reaches_the_env_as_false(lake):
    assert _train("--env-arg", "is_slippery=False") == 0
    config = json.loads((lake / "o" / "config.json").read_text())
    assert config["env_kwargs"]["env_kwargs"] == {"is_slippery": False}


@pytest.mark.parametrize("arg, message", [
    ("is_slippery=maybe", "FrozenLake-v1 expects true or false for 'is_slippery', got a "
                          "string"),
    ("is_slipery=false", "takes no argument 'is_slipery' (did you mean 'is_slippery'?)"),
])
def test_a_mismatched_env_arg_is_one_line_and_exit_2(lake, capsys, arg, message):
    assert _train("--env-arg", arg) == 2
    line = _one_line(capsys.readouterr().err)
    assert message in line and "Traceback" not in line
    assert not (lake / "o").exists()


def test_train_says_which_preset_it_chose_and_why(lake, capsys):
    assert _train() == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0] == (
        "preset reward-machines for cql (default: FrozenLake-v1 is not one of the thesis's "
        "worlds, where its tables were tuned; --preset to choose)")
    assert json.loads((lake / "o" / "config.json").read_text())["preset"] == "reward-machines"


def test_resume_keeps_the_preset_the_experiment_ran_with(lake, capsys):
    """A default that changed since must not refuse, or silently switch, an experiment."""
    assert _train("--preset", "thesis-letterworld") == 0
    capsys.readouterr()
    assert _train("--resume", "--seeds", "2") == 0
    out = capsys.readouterr().out
    assert out.startswith("preset thesis-letterworld for cql (the one o/config.json records, "
                          "kept by --resume)")
    assert json.loads((lake / "o" / "config.json").read_text())["seeds"] == 2


def test_every_seed_at_success_0_says_what_to_check(lake, capsys):
    # 400 steps with A.1's learning rate: Q-learning cannot have solved it
    assert main(["train", "corners.cra", "--env", "FrozenLake-v1", "--labels",
                 "lake_labels:labels", "--algo", "ql", "--preset", "thesis-letterworld",
                 "--steps", "400", "--seeds", "2", "--eval-every", "200", "--eval-episodes",
                 "1", "--quiet", "--workers", "1", "--out", "o", "--env-arg",
                 "is_slippery=false"]) == 0
    note = _one_line(capsys.readouterr().err)
    assert note.startswith("note: ql: every seed (2) ended at greedy success 0; check the "
                           "labelling (`cra probe corners.cra --env FrozenLake-v1 --labels "
                           "lake_labels:labels --env-arg is_slippery=false`")
    assert "the preset (thesis-letterworld; try --preset reward-machines)" in note
    assert note.endswith("and the budget (--steps 400)")


@pytest.mark.parametrize("ref, message", [
    ("lake_labels:label", "module 'lake_labels' has no attribute 'label' (did you mean "
                          "'labels'?)"),
    ("lake_label:labels", "cannot import 'lake_label' (did you mean 'lake_labels'?)"),
])
def test_a_wrong_labels_name_gets_a_did_you_mean(lake, capsys, ref, message):
    assert _train("--labels", ref) == 2
    assert message in _one_line(capsys.readouterr().err)


def test_config_and_plot_title_name_the_users_env(lake):
    from cra_lang.envs.labelling import ENV_ID
    from cra_lang.experiments.config import LABELLED_ID, ExperimentConfig
    from cra_lang.experiments.plots import curve_figure, load_curves

    assert LABELLED_ID == ENV_ID
    assert _train() == 0
    raw = json.loads((lake / "o" / "config.json").read_text())
    assert raw["env_name"] == "FrozenLake-v1" and raw["env_id"] == "LabelledGym-v0"
    config, curves = load_curves(lake / "o")
    assert curve_figure(config, curves).axes[0].get_title() == \
        "corners in FrozenLake-v1 (reward-machines)"
    # env_name is derived: an older config.json without it keeps its identity
    del raw["env_name"]
    assert ExperimentConfig.from_dict(raw).identity() == \
        ExperimentConfig.from_dict(json.loads((lake / "o" / "config.json").read_text())
                                   ).identity()


def test_the_trap_state_spec_checks_without_a_warning(lake, capsys):
    assert main(["analyze", "corners.cra", "--horizon", "20", "--trap-state", "trap.cra"]) == 0
    capsys.readouterr()
    assert main(["check", "trap.cra"]) == 0
    captured = capsys.readouterr()
    assert "warning" not in captured.err + captured.out
    assert "rejecting state(s) fail are left out" in (lake / "trap.cra").read_text()


NEVER_A_CORNER = '''
def labels(obs, action, next_obs, info):
    """A labelling mistake: cell 16 does not exist on the 4x4 lake."""
    return {16: {"corner"}, 15: {"goal"}}.get(int(next_obs), set())
'''


def test_probe_reports_what_held_and_what_the_task_needs(lake, capsys):
    assert main(["probe", "corners.cra", "--env", "FrozenLake-v1", "--labels",
                 "lake_labels:labels", "--env-arg", "is_slippery=false", "--steps", "3000"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("FrozenLake-v1: 3,000 random steps, ")
    assert out[2].split()[0] == "corner" and out[2].split()[-1] == "yes"
    assert out[-1] == "every proposition the task needs (corner, goal) held at least once"
    assert main(["probe", "corners.cra", "--env", "FrozenLake-v1", "--labels",
                 "lake_labels:labels", "--steps", "500", "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert report["steps"] == 500 and report["needed"] == ["corner", "goal"]
    assert set(report["reached"]) == {"touring", "done", "fail"}
    assert sum(report["held"].values()) > 0 and report["never_held"] == []


def test_probe_finds_the_labelling_mistake(lake, capsys):
    (lake / "bad_lake.py").write_text(NEVER_A_CORNER)
    assert main(["probe", "corners.cra", "--env", "FrozenLake-v1", "--labels",
                 "bad_lake:labels", "--steps", "2000"]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[-1].startswith("never held: corner; no accepting state is "
                                           "reachable without it: check the labelling")
    # and cra train says so before its first seed, on the short probe
    assert _train("--labels", "bad_lake:labels") == 0
    captured = capsys.readouterr()
    probe_line = [ln for ln in captured.out.splitlines() if ln.startswith("probe: ")]
    assert probe_line and "corner held on 0" in probe_line[0]
    assert "warning: corner never held in 2,000 random steps, and the task cannot be " \
           "completed without it" in captured.err
    assert "(cra probe corners.cra --env FrozenLake-v1 --labels bad_lake:labels --steps " \
           "20000 looks longer)" in captured.err


@pytest.mark.parametrize("extra, code, message", [
    (["--steps", "0"], 2, "--steps must be in 1..10,000,000"),
    (["--env-arg", "is_slippery=maybe"], 2, "expects true or false for 'is_slippery'"),
    (["--labels", "lake_labels:nope"], 2, "has no attribute 'nope'"),
    (["--env", "NoSuchEnv-v0"], 1, "cannot make environment 'NoSuchEnv-v0'"),
])
def test_probe_errors_are_one_line(lake, capsys, extra, code, message):
    args = ["probe", "corners.cra", "--env", "FrozenLake-v1", "--labels", "lake_labels:labels"]
    assert main([*args, *extra]) == code
    line = _one_line(capsys.readouterr().err)
    assert message in line and "Traceback" not in line


def test_probe_on_a_shipped_world_needs_no_labels(capsys):
    spec = str(EXAMPLE.parents[1] / "specs" / "letterworld" / "anbcn.cra")
    assert main(["probe", spec, "--env", "LetterWorld-v0", "--steps", "400"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("LetterWorld-v0: 400 random steps")
    assert main(["probe", spec, "--env", "FrozenLake-v1"]) == 1
    assert "FrozenLake-v1 reports no labels; pass --labels" in capsys.readouterr().err


def test_a_shipped_worlds_labels_get_the_probe_line_but_no_warning(capsys):
    """A random walk rarely touches PuckWorld's T1, which says nothing about its labels."""
    from cra_lang.rl.probe import ProbeReport

    report = ProbeReport("PuckWorld-v0", 200, 3, {"T1": 0}, {"u0": 3}, ("T1",),
                         users_labelling=False)
    assert len(report.brief("cra probe x")) == 1
    assert len(ProbeReport("X", 200, 3, {"T1": 0}, {"u0": 3}, ("T1",)).brief()) == 2
