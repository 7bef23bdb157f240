"""`cra analyze` and `cra report`: the JSON contract, exports, and bad input without tracebacks."""

from __future__ import annotations

import json

import numpy as np
import pytest

import cra_lang
from cra_lang.analysis.equivalence import compare
from cra_lang.cli.main import main

from .helpers import ANBCN, MAIL, NO_GOAL, SPARSE, machine


def _json(capsys, *argv):
    assert main(["analyze", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_json_contract(capsys):
    d = _json(capsys, str(ANBCN), "--horizon", "20")
    assert d["horizon"] == 20 and d["gamma_bound"] == 20
    assert d["reachable_configurations"] == d["emulating_rm"]["states"]
    for key in ("states", "transitions", "cyclomatic"):
        assert isinstance(d["cra"][key], int)
        assert isinstance(d["emulating_rm"][key], int)
    e = d["emulating_rm"]
    assert e["materialised"] is True
    assert e["states_formula"] == 4 * 21 and e["transitions_formula"] == 2 * 21 * 4
    assert all(d["theorems"].values())


def test_default_horizon_is_the_specs(capsys):
    assert _json(capsys, str(ANBCN))["horizon"] == 100


def test_max_states_gives_analytic_counts_only(capsys):
    d = _json(capsys, str(MAIL), "--max-states", "1000", "--no-code")
    e = d["emulating_rm"]
    assert e["materialised"] is False and e["states"] is None
    assert e["states_formula"] == 5 * 1001 ** 2


def test_exports(tmp_path, capsys):
    cra_out, txt_out, dot_out = tmp_path / "rm.cra", tmp_path / "rm.txt", tmp_path / "rm.dot"
    trap, graph, gml = tmp_path / "trap.cra", tmp_path / "g.dot", tmp_path / "g.graphml"
    for args in (["--emulate-rm", str(cra_out)], ["--emulate-rm", str(txt_out)],
                 ["--emulate-rm", str(dot_out)], ["--trap-state", str(trap), "--penalty", "-3"],
                 ["--graph", str(graph)], ["--graph", str(gml)]):
        assert main(["analyze", str(ANBCN), "--horizon", "8", *args]) == 0
    capsys.readouterr()
    assert compare(machine(ANBCN), cra_lang.load_machine(cra_out), 8).difference is None
    assert txt_out.read_text().count("ConstantRewardFunction") > 10
    assert dot_out.read_text().startswith("digraph")
    t = cra_lang.load_machine(trap)
    assert "trap" in t.states and any(r.text == "-3" for r in t.rewards)
    import networkx as nx

    g = nx.read_graphml(gml)
    assert g.number_of_nodes() == _json(capsys, str(ANBCN), "--horizon", "8",
                                        "--no-code")["reachable_configurations"]


@pytest.mark.parametrize("argv,code,message", [
    (["--horizon", "0"], 2, "positive"),
    (["--horizon", "-5"], 2, "positive"),
    (["--horizon", str(2 ** 62)], 2, "overflow"),
    (["--max-states", "0"], 2, "max-states"),
    (["--emulate-rm", "out.xyz", "--horizon", "5"], 1, ".cra, .txt or .dot"),
])
def test_bad_input_is_a_message_and_an_exit_code(argv, code, message, capsys, tmp_path,
                                                  monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["analyze", str(ANBCN), *argv]) == code
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_spec_without_horizon_or_goal(tmp_path, capsys):
    no_h = tmp_path / "noh.cra"
    no_h.write_text(ANBCN.read_text().replace("horizon 100\n", ""))
    assert main(["analyze", str(no_h)]) == 2
    assert "--horizon" in capsys.readouterr().err
    bad = tmp_path / "nogoal.cra"
    bad.write_text(NO_GOAL)
    assert main(["analyze", str(bad)]) == 1  # `cra check` already refuses it
    assert "accept" in capsys.readouterr().err


def test_no_accepting_terminal_reachable_is_refused(tmp_path, capsys):
    # an accept state the rules never lead to: `cra check` refuses the spec first ...
    text = ANBCN.read_text().replace("u1 -> done on n == 0 reward 1", "u1 -> fail on n == 0")
    spec = tmp_path / "unreach.cra"
    spec.write_text(text)
    code = main(["analyze", str(spec)])
    err = capsys.readouterr().err
    assert code == 1 and ("accept" in err) and "Traceback" not in err
    # ... and the analysis refuses such a machine itself (machines need not come from a spec)
    import dataclasses

    from cra_lang.analysis.summary import AnalysisError, validate

    m = machine(ANBCN)
    done, fail = m.state_index("done"), m.state_index("fail")
    rerouted = dataclasses.replace(m, next_state=np.where(m.next_state == done, fail,
                                                          m.next_state))
    validate(m, 100)  # the original is fine
    with pytest.raises(AnalysisError, match="no reachable accepting terminal"):
        validate(rerouted, 100)


def test_export_refused_when_the_goal_is_beyond_the_horizon(tmp_path, capsys):
    out = tmp_path / "rm.cra"
    assert main(["analyze", str(SPARSE), "--horizon", "5", "--emulate-rm", str(out)]) == 1
    assert "raise --horizon" in capsys.readouterr().err and not out.exists()


@pytest.mark.slow
def test_report_writes_markdown_json_and_plots(tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["report", str(ANBCN), "--horizons", "5:15:5", "--out", str(out)]) == 0
    names = {p.name for p in out.iterdir()}
    assert {"report.md", "report.json"} <= names
    for n in ("states", "transitions", "cyclomatic"):
        assert {f"{n}.png", f"{n}.svg"} <= names
    rows = json.loads((out / "report.json").read_text())["rows"]
    assert [r["horizon"] for r in rows] == [5, 10, 15]
    assert rows[0]["emulating_rm"]["states"] < rows[-1]["emulating_rm"]["states"]
    assert main(["report", str(ANBCN), "--horizons", "0:5", "--out", str(out)]) == 2
    assert main(["report", str(ANBCN), "--horizons", "a:b", "--out", str(out)]) == 2


@pytest.mark.parametrize("flag, name", [("--emulate-rm", "x.txt"), ("--trap-state", "x.cra"),
                                        ("--graph", "x.dot")])
def test_an_unwritable_output_is_named_in_one_line(tmp_path, capsys, flag, name):
    target = tmp_path / "missing" / name
    assert main(["analyze", str(ANBCN), "--horizon", "10", flag, str(target)]) == 1
    err = capsys.readouterr().err.strip()
    assert err == f"error: cannot write {target}: No such file or directory"
