"""Packed studies (experiments/results.py, `cra pack`): one compressed file that every reader,
`--resume` included, reads as it reads loose curve files, and that loses nothing."""

from __future__ import annotations

import json
import lzma
import subprocess
import sys
from pathlib import Path

import pytest

from cra_lang.cli.main import main
from cra_lang.experiments.config import ExperimentError
from cra_lang.experiments.results import (
    PACK,
    algo_curves,
    load_curve,
    pack_study,
    packed_curves,
    pending_runs,
    study_curves,
)
from tests.rl.tabular.corridor import ENV_ID, SPEC

ROOT = Path(__file__).resolve().parents[2]


def _train(tmp_path: Path, *extra: str) -> int:
    spec = tmp_path / "t.cra"
    spec.write_text(SPEC)
    return main(["train", str(spec), "--env", ENV_ID, "--algo", "ql,cql", "--steps", "600",
                 "--eval-every", "300", "--quiet", "--workers", "1",
                 "--out", str(tmp_path / "o"), *extra])


def _loose(out: Path) -> dict[str, dict]:
    return {str(p.relative_to(out)): json.loads(p.read_text())
            for p in sorted(out.glob("*/seed_*.json"))}


def _table(out: Path) -> str:
    done = subprocess.run([sys.executable, "scripts/experiments/table.py", str(out)],
                          cwd=ROOT, capture_output=True, text=True, check=True)
    return done.stdout


@pytest.mark.slow
def test_a_packed_study_reads_resumes_and_unpacks_as_it_was(tmp_path, capsys) -> None:
    assert _train(tmp_path, "--seeds", "3") == 0
    out = tmp_path / "o"
    before, table = _loose(out), _table(out)
    assert len(before) == 6

    assert main(["pack", str(out)]) == 0
    assert "6 curves in curves.jsonl.xz, 6 loose files folded in" in capsys.readouterr().out
    assert _loose(out) == {} and (out / PACK).is_file()
    assert (out / "ql" / "summary.json").is_file()  # only curve files are folded in
    assert _table(out) == table  # the same rows from the same curves, in the same order
    assert [c["seed"] for c in algo_curves(out, "ql")] == [0, 1, 2]
    assert load_curve(out, "cql", 2) == before["cql/seed_2.json"]
    assert main(["plot", str(out), "--out", str(tmp_path / "c.png")]) == 0

    assert _train(tmp_path, "--seeds", "4", "--resume") == 0  # only the new seed runs
    assert sorted(_loose(out)) == ["cql/seed_3.json", "ql/seed_3.json"]
    assert len(study_curves(out)) == 8
    assert main(["pack", str(out)]) == 0
    assert _loose(out) == {} and len(packed_curves(out)) == 8
    capsys.readouterr()

    assert main(["pack", "--unpack", str(out)]) == 0
    assert not (out / PACK).exists()
    after = _loose(out)
    assert {k: v for k, v in after.items() if k in before} == before  # the same curves back


def test_a_pack_that_cannot_be_read_stops_resume_and_pack_and_is_kept(tmp_path, capsys) -> None:
    assert _train(tmp_path, "--seeds", "2") == 0
    out = tmp_path / "o"
    assert main(["pack", str(out)]) == 0
    data = (out / PACK).read_bytes()
    (out / PACK).write_bytes(data[: len(data) // 2])  # truncated
    with pytest.raises(ExperimentError, match="cannot be read"):
        packed_curves(out)
    capsys.readouterr()
    assert _train(tmp_path, "--seeds", "2", "--resume") == 1
    err = capsys.readouterr().err
    assert "curves.jsonl.xz cannot be read" in err and "Traceback" not in err
    assert main(["pack", str(out)]) == 1
    assert (out / PACK).read_bytes() == data[: len(data) // 2]  # nothing overwritten


def test_incomplete_curve_files_stay_loose_and_are_run_again(tmp_path, capsys) -> None:
    assert _train(tmp_path, "--seeds", "2") == 0
    out = tmp_path / "o"
    (out / "cql" / "seed_1.json").write_text('{"complete": false}')
    n, removed = pack_study(out)
    assert (n, removed) == (3, 3)
    assert (out / "cql" / "seed_1.json").exists()
    from cra_lang.experiments.config import ExperimentConfig

    config = ExperimentConfig.from_dict(json.loads((out / "config.json").read_text()))
    assert pending_runs(config, out) == [("cql", 1)]
    with lzma.open(out / PACK, "rt") as f:
        lines = f.read().splitlines()
    assert [(json.loads(x)["algo"], json.loads(x)["seed"]) for x in lines] == \
        [("cql", 0), ("ql", 0), ("ql", 1)]  # sorted: the same study packs to the same bytes


def test_pack_refuses_a_directory_that_is_not_a_study(tmp_path, capsys) -> None:
    assert main(["pack", str(tmp_path)]) == 1
    assert "is not a `cra train` directory" in capsys.readouterr().err
