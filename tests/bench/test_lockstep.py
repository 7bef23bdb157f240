"""`cra bench lockstep -- --single-only`: the one-seed pair alone, with CPU seconds and load."""

from __future__ import annotations

import json

from cra_lang.bench.lockstep import main


def test_single_only_times_just_the_one_seed_pair(tmp_path, capsys):
    out = tmp_path / "single.json"
    assert main(["--quick", "--single-only", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "engine/today" in text and "median CPU" in text and "CQL lockstep" not in text
    single = json.loads(out.read_text())["single"]
    assert single["rounds"] == 1 and single["steps"] == 1000
    assert len(single["engine_cpu_s"]) == len(single["process_cpu_s"]) == 1
    assert single["engine_median"] > 0 and single["process_median"] > 0
    assert single["engine_over_process"] == single["engine_median"] / single["process_median"]
