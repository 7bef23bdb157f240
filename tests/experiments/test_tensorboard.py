"""`cra train --tensorboard`: every trainer's runs, read back by TensorBoard's own readers, are
their seed files value for value."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from cra_lang.cli.main import main
from cra_lang.experiments.tensorboard import EVENTS_NAME, RUN, SERIES, masked_crc32c, run_values
from tests.rl.tabular.corridor import ENV_ID, SPEC

pytest.importorskip("tensorboard", reason="tensorboard is not installed "
                    "(pip install 'cra-lang[tensorboard]')")

ROOT = Path(__file__).resolve().parents[2]
PUCK = ROOT / "specs/puckworld/t1t2t3_dense.cra"


def _tabular(tmp_path: Path, *extra: str, algos: str = "ql,cql", seeds: int = 2) -> Path:
    spec = tmp_path / "t.cra"
    spec.write_text(SPEC)
    out = tmp_path / "o"
    assert main(["train", str(spec), "--env", ENV_ID, "--algo", algos, "--steps", "600",
                 "--seeds", str(seeds), "--eval-every", "200", "--quiet", "--workers", "1",
                 "--out", str(out), *extra]) == 0
    return out


def _deep(tmp_path: Path, engine: str, *extra: str) -> Path:
    pytest.importorskip("stable_baselines3", reason="the deep extra is not installed")
    out = tmp_path / f"deep-{engine}"
    assert main(["train", str(PUCK), "--env", "PuckWorld-v0", "--algo", "dqn,cdqn", "--preset",
                 "smoke", "--steps", "150", "--eval-every", "75", "--eval-episodes", "2",
                 "--seeds", "2", "--env-arg", "max_steps=60", "--set", "learning_starts=40",
                 "--set", "net_arch=16,16", "--engine", engine, "--device", "cpu", "--quiet",
                 "--workers", "1", "--out", str(out), *extra]) == 0
    return out


def _read(run: Path) -> dict[str, list[tuple[int, float]]]:
    """tag -> [(step, value)], read with TensorBoard's EventAccumulator (tensors: the float64
    scalars are exact)."""
    from tensorboard.backend.event_processing import event_accumulator
    from tensorboard.util import tensor_util

    acc = event_accumulator.EventAccumulator(str(run), size_guidance={"tensors": 0})
    acc.Reload()
    return {tag: [(e.step, float(tensor_util.make_ndarray(e.tensor_proto)))
                  for e in acc.Tensors(tag)] for tag in acc.Tags()["tensors"]}


def _check_equal_to_seed_files(out: Path, logdir: Path, algos: tuple[str, ...], seeds: int):
    for algo in algos:
        for seed in range(seeds):
            curve = json.loads((out / algo / f"seed_{seed}.json").read_text())
            run = logdir / algo / f"seed_{seed}"
            assert [p.name for p in run.iterdir()] == [EVENTS_NAME]
            got = _read(run)
            want = {tag: [(s, float(v)) for s, v in zip(curve["steps"], curve[key], strict=True)
                          if v is not None] for tag, key in SERIES.items()}
            want = {t: v for t, v in want.items() if v}
            last = curve["steps"][-1]
            want.update({tag: [(last, v)] for tag, v in run_values(curve).items()})
            assert got == want, f"{algo} seed {seed}"
            assert {"greedy/success", "greedy/return", "run/steps_to_solve",
                    "run/steps_per_second"} <= set(got)
            solve = curve["steps_to_solve"]
            assert got["run/steps_to_solve"] == [(last, float(last if solve is None else solve))]
            assert got["run/steps_per_second"] == [(last, curve["steps_per_second"])]


def _ui_scalars(logdir: Path) -> dict[str, dict[str, list[float]]]:
    """What TensorBoard's scalars dashboard reads (its data provider over the multiplexer)."""
    from tensorboard.backend.event_processing import data_provider, plugin_event_multiplexer
    from tensorboard.context import RequestContext

    mux = plugin_event_multiplexer.EventMultiplexer()
    mux.AddRunsFromDirectory(str(logdir))
    mux.Reload()
    provider = data_provider.MultiplexerDataProvider(mux, str(logdir))
    ctx = RequestContext()
    tags = provider.list_scalars(ctx, experiment_id="", plugin_name="scalars")
    data = provider.read_scalars(ctx, experiment_id="", plugin_name="scalars",
                                 downsample=10_000, run_tag_filter=None)
    assert set(tags) == set(data)
    return {run: {tag: [p.value for p in pts] for tag, pts in by_tag.items()}
            for run, by_tag in data.items()}


def test_masked_crc32c_is_tensorflows():
    from tensorboard.compat.tensorflow_stub.pywrap_tensorflow import masked_crc32c as theirs

    for data in (b"", b"a", bytes(range(256)), os.urandom(1000)):
        assert masked_crc32c(data) == theirs(data)


def test_tabular_lockstep_runs_read_back_equal(tmp_path):
    out = _tabular(tmp_path, "--engine", "lockstep", "--tensorboard")
    _check_equal_to_seed_files(out, out / "tensorboard", ("ql", "cql"), 2)
    ui = _ui_scalars(out / "tensorboard")
    assert set(ui) == {"ql/seed_0", "ql/seed_1", "cql/seed_0", "cql/seed_1"}  # run names
    curve = json.loads((out / "cql" / "seed_1.json").read_text())
    assert ui["cql/seed_1"]["greedy/success"] == curve["success"]


def test_tabular_process_engine_runs_read_back_equal(tmp_path):
    logdir = tmp_path / "tb"
    out = _tabular(tmp_path, "--engine", "process", "--tensorboard", str(logdir),
                   algos="ql,hcra")
    _check_equal_to_seed_files(out, logdir, ("ql", "hcra"), 2)


@pytest.mark.slow
def test_deep_lockstep_runs_read_back_equal(tmp_path):
    out = _deep(tmp_path, "lockstep", "--tensorboard")
    _check_equal_to_seed_files(out, out / "tensorboard", ("dqn", "cdqn"), 2)


@pytest.mark.slow
def test_deep_sb3_runs_read_back_equal(tmp_path):
    out = _deep(tmp_path, "process", "--tensorboard")
    _check_equal_to_seed_files(out, out / "tensorboard", ("dqn", "cdqn"), 2)


def test_resume_writes_the_events_of_finished_runs_without_training(tmp_path, capsys):
    out = _tabular(tmp_path)
    assert not (out / "tensorboard").exists()  # off unless asked for
    before = {p: p.stat().st_mtime_ns for p in out.rglob("seed_*.json")}
    out2 = _tabular(tmp_path, "--resume", "--tensorboard")
    assert out2 == out
    assert {p: p.stat().st_mtime_ns for p in out.rglob("seed_*.json")} == before  # no rerun
    _check_equal_to_seed_files(out, out / "tensorboard", ("ql", "cql"), 2)
    assert "tensorboard --logdir" in capsys.readouterr().out
    # once more: the files are replaced, not doubled
    _tabular(tmp_path, "--resume", "--tensorboard")
    _check_equal_to_seed_files(out, out / "tensorboard", ("ql", "cql"), 2)


@pytest.mark.slow
def test_tabular_runs_import_no_torch(tmp_path):
    spec = tmp_path / "t.cra"
    spec.write_text(SPEC)
    code = ("import sys\nfrom cra_lang.cli.main import main\n"
            f"code = main(['train', {str(spec)!r}, '--env', {ENV_ID!r}, '--algo', 'cql', "
            f"'--steps', '300', '--seeds', '2', '--eval-every', '100', '--quiet', "
            f"'--workers', '1', '--out', {str(tmp_path / 'o')!r}, '--tensorboard'])\n"
            "print('CODE', code, 'TORCH', 'torch' in sys.modules)\n")
    r = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True,
                       check=True, env={**os.environ, "PYTHONPATH": str(ROOT)})
    assert "CODE 0 TORCH False" in r.stdout
    assert (tmp_path / "o" / "tensorboard" / "cql" / "seed_1" / EVENTS_NAME).is_file()


def test_sweeps_get_one_log_directory_with_a_folder_per_point(tmp_path):
    spec = tmp_path / "p.cra"
    spec.write_text(SPEC.replace("horizon 30", "param H = 30 in 10..40\nhorizon H"))
    out = tmp_path / "o"
    assert main(["train", str(spec), "--env", ENV_ID, "--algo", "ql", "--steps", "300",
                 "--seeds", "1", "--eval-every", "100", "--quiet", "--workers", "1",
                 "--param", "H=20,30", "--out", str(out), "--tensorboard"]) == 0
    runs = sorted(str(p.parent.relative_to(out / "tensorboard"))
                  for p in (out / "tensorboard").rglob(EVENTS_NAME))
    assert runs == ["H=20/ql/seed_0", "H=30/ql/seed_0"]


def test_flag_errors_are_one_line(tmp_path, capsys, monkeypatch):
    afile = tmp_path / "f"
    afile.write_text("x")
    spec = tmp_path / "t.cra"
    spec.write_text(SPEC)
    args = ["train", str(spec), "--env", ENV_ID, "--algo", "ql", "--steps", "300", "--quiet",
            "--out", str(tmp_path / "o")]
    assert main([*args, "--tensorboard", str(afile)]) == 2
    err = capsys.readouterr().err
    assert err == f"error: --tensorboard {afile} exists and is not a directory\n"
    monkeypatch.setitem(sys.modules, "tensorboard", None)
    assert main([*args, "--tensorboard"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: --tensorboard needs the tensorboard extra") and \
        err.count("\n") == 1


def test_every_tag_is_documented():
    text = (ROOT / "docs" / "training.md").read_text()
    for tag in (*SERIES, *RUN):
        assert f"`{tag}`" in text
