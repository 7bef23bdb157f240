"""The analysis of continuing tasks (no accepting state; Definition 1 allows F = {}): Γ, the
emulating RM, the trap-state CRA, the potentials and `cra analyze`."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from cra_lang.analysis.emulating_rm import emulate
from cra_lang.analysis.potentials import (
    emulating_rm_value_potential,
    horizon_path_potential,
    rs_cra_potential,
)
from cra_lang.analysis.summary import analyze
from cra_lang.analysis.trap_state import trap_state_machine
from cra_lang.api import load_machine
from cra_lang.cli.main import main
from cra_lang.machine.configurations import gamma_bound

ROOT = Path(__file__).resolve().parents[2]
PATROL = ROOT / "specs" / "officeworld" / "patrol_continuing.cra"

LAPS = """\
machine laps
horizon 6
continuing
propositions a, g, x exclusive
counters n
states u0, u1
start u0
reject fail
u0 -> u1 on a
u0 -> fail on x
u0 -> u0 otherwise
u1 -> u0 on g do n += 1 reward 1
u1 -> fail on x
u1 -> u1 otherwise
"""


def _laps():
    return load_machine(LAPS)


def test_gamma_and_the_emulating_rm():
    m = _laps()
    assert gamma_bound(m, 6) == 6
    rm = emulate(m, 6)
    assert rm.machine().continuing and not rm.machine().accepting.any()
    # laps 0..3 are reachable in 6 labels (a g a g a g), in u0 and u1, plus fail
    assert set(rm.counters[:, 0].tolist()) == {0, 1, 2, 3}


def test_the_trap_state_cra_keeps_the_task_continuing():
    trap = trap_state_machine(_laps())
    assert trap.continuing and trap.success_return is None
    assert not trap.rejecting[trap.next_state[0]].any()  # failing transitions go to the trap


def test_potentials_value_the_return_still_to_earn():
    m = _laps()
    dp = horizon_path_potential(m, 6)
    # from the start, 6 labels earn at most 3 laps; one lap in, at most 2 more in 4 labels
    assert dp(0, (0,)) == 3.0
    rm = emulate(m, 6)
    one_lap = rm.index.lookup(np.array([0]), np.array([[1]]))[0]
    assert dp.values[one_lap] == 2.0
    rs = rs_cra_potential(m, 6)  # the distance to "anywhere but the trap" is 0 off the trap
    assert rs(0, (0,)) == 0.0 and rs(1, (2,)) == 0.0
    vi = emulating_rm_value_potential(m, 6, gamma=0.9)
    assert np.isfinite(vi.values).all() and vi(1, (0,)) < vi(0, (0,))  # u1 is a lap closer


def test_analyze_reports_a_continuing_task(tmp_path, capsys):
    info, rm = analyze(_laps(), 6)
    assert info["continuing"] is True and rm is not None
    out = tmp_path / "rm.cra"
    assert main(["analyze", str(PATROL), "--horizon", "20", "--emulate-rm", str(out),
                 "--trap-state", str(tmp_path / "trap.cra"), "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["continuing"] is True
    for f in (out, tmp_path / "trap.cra"):
        assert "\ncontinuing success >= 2\n" in f.read_text()
        assert main(["check", str(f)]) == 0
