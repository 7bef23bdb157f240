"""`cra train` flags and inputs: every mistake is one line and exit 1 or 2, never a traceback;
workers die with the parent; incomplete seed files are re-run."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cra_lang.cli.main import main
from tests.rl.tabular.corridor import ENV_ID, SPEC

ROOT = Path(__file__).resolve().parents[2]


def _train(tmp_path, *extra, out=None):
    spec_path = tmp_path / "t.cra"
    spec_path.write_text(SPEC)
    return main(["train", str(spec_path), "--env", ENV_ID, "--algo", "ql", "--steps", "600",
                 "--seeds", "1", "--eval-every", "300", "--quiet", "--workers", "1",
                 "--out", str(out or tmp_path / "o"), *extra])


def _one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err and "internal error" not in err
    return lines[0]


@pytest.mark.parametrize("extra, message", [
    (["--set", "lr=abc"], "lr='abc': must be a number in (0, 1]"),
    (["--set", "lr=nan"], "lr='nan': must be a number in (0, 1]"),
    (["--set", "lr=-5"], "lr='-5'"),
    (["--set", "gamma=2"], "gamma='2': must be a number in [0, 1]"),
    (["--set", "rm_horizon=1.5"], "an integer"),
    (["--set", "lrr=0.1"], "did you mean 'lr'"),
    (["--steps", "0"], "--steps must be a positive integer (got 0)"),
    (["--steps", "-5"], "--steps must be a positive integer"),
    (["--seed", "-7"], "--seed must be a non-negative integer"),
    (["--eval-every", "0"], "--eval-every must be a positive integer"),
    (["--eval-episodes", "0"], "--eval-episodes must be a positive integer"),
    (["--seeds", "0"], "--seeds must be a positive integer"),
    (["--workers", "0"], "--workers must be a positive integer"),
    (["--algo", "cqll"], "did you mean 'cql'"),
    (["--preset", "thesis-letterwrld"], "did you mean 'thesis-letterworld'"),
    (["--ray-address", "127.0.0.1:1"], "--ray-address needs --backend ray"),
    # flags that used to hang building 10^11 seed runs, overflow a seed or exhaust memory
    (["--seeds", "100000000000"], "--seeds 100,000,000,000 is more than the 100,000"),
    (["--seed", "99999999999999999999999"], "--seed + --seeds must be at most 10,000,000"),
    (["--seed", "9999999", "--seeds", "2"], "(got 10,000,001)"),
    (["--eval-episodes", "1000000000000"], "--eval-episodes 1,000,000,000,000 is more than"),
])
def test_bad_flags_are_one_line_and_exit_2(tmp_path, capsys, extra, message):
    assert _train(tmp_path, *extra) == 2
    assert message in _one_line(capsys.readouterr().err)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("arg, message", [
    ("observation=ego", "observation must be one of absolute, relative, got 'ego'"),
    ("max_steps=0", "max_steps must be a positive integer, got 0"),
])
def test_env_arguments_the_env_refuses_are_one_line(tmp_path, capsys, arg, message):
    """A value the env's constructor refuses is reported before any run, not mid-training."""
    code = main(["train", str(ROOT / "specs/puckworld/t1t2t3_dense.cra"), "--env",
                 "PuckWorld-v0", "--env-arg", arg, "--algo", "dqn", "--steps", "50",
                 "--quiet", "--out", str(tmp_path / "o")])
    assert code == 1
    line = _one_line(capsys.readouterr().err)
    assert "environment 'PuckWorld-v0' rejected its arguments" in line and message in line
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize("arg, message", [
    ("max_steps=abc", "PuckWorld-v0 expects an integer for 'max_steps', got a string"),
    ("speed=3", "PuckWorld-v0 takes no argument 'speed'"),
])
def test_env_arguments_the_constructor_rules_out_are_usage_errors(tmp_path, capsys, arg,
                                                                   message):
    """The constructor's annotations and names are read before anything is built: exit 2."""
    code = main(["train", str(ROOT / "specs/puckworld/t1t2t3_dense.cra"), "--env",
                 "PuckWorld-v0", "--env-arg", arg, "--algo", "dqn", "--steps", "50",
                 "--quiet", "--out", str(tmp_path / "o")])
    assert code == 2
    assert message in _one_line(capsys.readouterr().err)
    assert not (tmp_path / "o").exists()


def test_out_an_existing_file(tmp_path, capsys):
    target = tmp_path / "results.txt"
    target.write_text("keep me")
    assert _train(tmp_path, out=target) == 2
    assert "exists and is not a directory" in _one_line(capsys.readouterr().err)
    assert target.read_text() == "keep me"


def test_set_values_are_typed_in_the_config(tmp_path):
    assert _train(tmp_path, "--set", "lr=1", "--set", "rm_horizon=none") == 0
    hyper = json.loads((tmp_path / "o" / "config.json").read_text())["hypers"]["ql"]
    assert hyper["lr"] == 1.0 and isinstance(hyper["lr"], float) and hyper["rm_horizon"] is None


def test_set_reaches_fields_the_preset_leaves_out(tmp_path):
    """high_lr / reject_options are not in a preset's dict at their defaults, yet settable."""
    assert _train(tmp_path, "--set", "reject_options=0", "--set", "high_lr=0.1") == 0
    hyper = json.loads((tmp_path / "o" / "config.json").read_text())["hypers"]["ql"]
    assert hyper["reject_options"] == 0 and hyper["high_lr"] == 0.1


@pytest.mark.parametrize("module, algo, extra", [
    ("gymnasium", "ql", "rl"), ("rich", "ql", "rl"), ("torch", "dqn", "deep"),
    ("stable_baselines3", "cdqn", "deep")])
def test_a_missing_extra_is_named_with_its_pip_line(tmp_path, capsys, monkeypatch, module,
                                                    algo, extra):
    monkeypatch.setitem(sys.modules, module, None)  # import fails as if not installed
    assert _train(tmp_path, "--algo", algo) == 1
    line = _one_line(capsys.readouterr().err)
    assert module in line and f"'cra-lang[{extra}]'" in line and "pip install" in line


def test_a_missing_ray_is_named_with_its_pip_line(tmp_path, capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)
    assert _train(tmp_path, "--backend", "ray") == 1
    assert "pip install 'cra-lang[ray]'" in _one_line(capsys.readouterr().err)


def test_ray_address_on_a_closed_port_fails_fast(tmp_path, capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]  # closed once the block ends
    start = time.monotonic()
    code = _train(tmp_path, "--backend", "ray", "--ray-address", f"127.0.0.1:{port}")
    assert time.monotonic() - start < 10
    assert code == 1
    assert "cannot reach the Ray cluster" in _one_line(capsys.readouterr().err)
    assert not (tmp_path / "o").exists()


def test_help_lists_every_algorithm_and_preset(capsys):
    from cra_lang.rl.presets import PRESETS
    from cra_lang.rl.registry import ALGORITHMS

    with pytest.raises(SystemExit):
        main(["train", "--help"])
    out = capsys.readouterr().out
    for name, spec in [*ALGORITHMS.items(), *PRESETS.items()]:
        assert f"  {name} " in out and spec.description in out


@pytest.mark.slow
@pytest.mark.parametrize("content", ['{"complete": true}', '{"complete": tr', "[]", "[" * 100_000,
                                     '{"complete": true, "steps": "x"}'])
def test_an_incomplete_seed_file_is_rerun_on_resume(tmp_path, capsys, content):
    assert _train(tmp_path) == 0
    seed_file = tmp_path / "o" / "ql" / "seed_0.json"
    good = json.loads(seed_file.read_text())
    seed_file.write_text(content)
    capsys.readouterr()
    assert _train(tmp_path, "--resume") == 0
    warning = _one_line(capsys.readouterr().err)
    assert warning.startswith("warning: ") and "seed_0.json" in warning
    again = json.loads(seed_file.read_text())
    assert again["complete"] and again["success"] == good["success"]


def test_summarize_skips_an_incomplete_seed_file(tmp_path, capsys):
    from cra_lang.experiments.config import ExperimentConfig
    from cra_lang.experiments.summary import summarize

    assert _train(tmp_path, "--seeds", "2") == 0
    out = tmp_path / "o"
    (out / "ql" / "seed_1.json").write_text('{"complete": true}')
    config = ExperimentConfig.from_dict(json.loads((out / "config.json").read_text()))
    capsys.readouterr()
    assert summarize(config, out, n_resamples=100)["ql"]["runs"] == 1
    assert "seed_1.json" in _one_line(capsys.readouterr().err)


# ------------------------------------------------------------------------ workers
def _children(pid: int) -> set[int]:
    out = set()
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            out.add(int(stat.parent.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _threads(pid: int) -> int:
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return 0
    return int(status.split("Threads:", 1)[1].split()[0])


def _start_pool(tmp_path) -> tuple[subprocess.Popen, set[int], Path]:
    """`cra train --workers 2` on runs far too long to finish, once both workers are set up."""
    spec = tmp_path / "t.cra"
    spec.write_text(SPEC)
    out = tmp_path / "o"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [sys.executable, "-m", "cra_lang.cli", "train", str(spec), "--env", ENV_ID,
         "--algo", "ql,cql", "--seeds", "2", "--steps", "50000000", "--eval-every", "1000000",
         "--workers", "2", "--quiet", "--out", str(out)],
        cwd=ROOT, env=env, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 90
    children: set[int] = set()
    while time.monotonic() < deadline and proc.poll() is None:
        children |= _children(proc.pid)
        # a worker past its initializer runs the parent watchdog thread (the resource
        # tracker and a worker still starting up have one thread)
        if sum(_threads(p) >= 2 for p in children) >= 2:
            break
        time.sleep(0.2)
    assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
    assert sum(_threads(p) >= 2 for p in children) >= 2, children
    time.sleep(1)
    return proc, children | _children(proc.pid), out


def _wait_dead(pids: set[int], within: float) -> set[int]:
    deadline = time.monotonic() + within
    while time.monotonic() < deadline and any(_alive(p) for p in pids):
        time.sleep(0.1)
    return {p for p in pids if _alive(p)}


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_workers_die_with_a_killed_parent_and_write_nothing(tmp_path):
    proc, children, out = _start_pool(tmp_path)
    files = sorted(out.rglob("*"))
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    survivors = _wait_dead(children, within=5)
    try:
        assert not survivors, f"workers outlived the parent: {survivors}"
    finally:
        for p in survivors:
            os.kill(p, signal.SIGKILL)
    time.sleep(1)
    assert sorted(out.rglob("*")) == files  # nothing written after the parent died


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_sigterm_stops_the_pool(tmp_path):
    proc, children, _out = _start_pool(tmp_path)
    proc.send_signal(signal.SIGTERM)
    try:
        code = proc.wait(timeout=15)
    finally:
        survivors = _wait_dead(children, within=5)
        for p in survivors:
            os.kill(p, signal.SIGKILL)
    assert code == 130 and not survivors
    assert "rerun with --resume" in proc.stderr.read()


def test_a_deep_experiment_resumes(tmp_path, capsys):
    pytest.importorskip("stable_baselines3")
    from tests.rl.deep import toy

    spec = tmp_path / "press3.cra"
    spec.write_text(toy.SPEC)
    args = ["train", str(spec), "--env", toy.ENV_ID, "--algo", "dqn", "--preset", "smoke",
            "--steps", "400", "--eval-every", "200", "--eval-episodes", "2", "--workers", "1",
            "--quiet", "--out", str(tmp_path / "d"), "--set", "net_arch=16,16"]
    assert main([*args, "--seeds", "1"]) == 0
    # config.json stores net_arch as a list: the same experiment, extended by a seed
    assert main([*args, "--seeds", "2", "--resume"]) == 0, capsys.readouterr().err
    config = json.loads((tmp_path / "d" / "config.json").read_text())
    assert config["seeds"] == 2 and config["hypers"]["dqn"]["net_arch"] == [16, 16]
