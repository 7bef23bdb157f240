"""The task variants of the PuckWorld barrier study (issue 29): what each spec changes.

t1t2t3_dense_n at N = 10 is t1t2t3_dense; the lenient spec does not fail on a target that is
not yet due, the no-enemy spec not on the enemy, and t1_dense is the first phase alone.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from cra_lang import load_machine
from cra_lang.cli.main import main
from cra_lang.rl.labels import LabelReader

ROOT = Path(__file__).resolve().parents[2]
SPECS = ROOT / "specs" / "puckworld"
FEATS = {name: np.array([0.5, 0.5]) for name in ("agent", "t1", "t2", "t3")}


def _run(spec: str, trace: list[set[str]], params: dict[str, int] | None = None) -> str:
    """The machine state after `trace` (a list of true-proposition sets)."""
    path = SPECS / spec
    m = load_machine(path.read_text(), file=str(path), params=params or {})
    read = LabelReader(m)
    u, c = m.initial()
    for props in trace:
        u, c, _ = m.step(u, c, read(frozenset(props)), FEATS)
    return m.states[u]


def test_the_tracking_count_as_a_parameter_is_the_dense_task_at_ten(capsys) -> None:
    assert main(["diff", str(SPECS / "t1t2t3_dense_n.cra"), str(SPECS / "t1t2t3_dense.cra"),
                 "--horizon", "40"]) == 0
    assert "same rewards and terminations" in capsys.readouterr().out
    three = [{"T1"}] * 3 + [set()] + [{"T2"}] * 3 + [set()] + [{"T3"}] * 3 + [set()]
    assert _run("t1t2t3_dense_n.cra", three, {"N": 3}) == "done"
    assert _run("t1t2t3_dense.cra", three) != "done"


@pytest.mark.parametrize(("spec", "trace", "want"), [
    ("t1t2t3_dense.cra", [{"T2"}], "fail"),
    ("t1t2t3_dense_lenient.cra", [{"T2"}, {"T3"}], "u0"),  # not yet due: no failure
    ("t1t2t3_dense_lenient.cra", [{"E"}], "fail"),
    ("t1t2t3_dense_noenemy.cra", [{"E"}] * 5, "u0"),  # the enemy fails nothing
    ("t1t2t3_dense_noenemy.cra", [{"T3"}], "fail"),
    ("t1_dense.cra", [{"T1"}] * 10 + [set()], "done"),
    ("t1_dense.cra", [{"T1"}] * 4 + [{"T2"}], "fail"),
])
def test_each_variant_changes_what_its_name_says(spec: str, trace: list, want: str) -> None:
    assert _run(spec, trace) == want
