"""The longest-path RS-CRA reading as a shaping (issue 15): selection, invariance, both engines."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import cra_lang
from cra_lang.analysis.emulating_rm import emulate
from cra_lang.analysis.potentials import rs_cra_longest_potential, value_iteration
from cra_lang.analysis.trap_state import trap_state_machine
from cra_lang.cli.main import main
from cra_lang.rl.presets import get_preset
from cra_lang.rl.registry import get_algorithm
from cra_lang.rl.shaping import learning_machine
from tests.rl import test_lockstep as lockstep_tests

ROOT = Path(__file__).resolve().parents[2]
ANBCN = ROOT / "specs" / "letterworld" / "anbcn.cra"
LONGEST = ("cql+rs-longest", "hcra+rs-longest")


def _task():
    return cra_lang.load_machine(ANBCN.read_text())


@pytest.mark.parametrize("algo, twin", [("cql+rs-longest", "cql+rs"),
                                        ("hcra+rs-longest", "hcra+rs")])
def test_the_variants_differ_from_their_twins_only_in_the_potential(algo, twin):
    a, b = get_algorithm(algo).variant, get_algorithm(twin).variant
    assert (a.hierarchical, a.counterfactual, a.emulating) == (b.hierarchical, b.counterfactual,
                                                               b.emulating)
    assert (a.shaping, b.shaping) == ("rs-cra-longest", "rs-cra")
    for preset in ("thesis-letterworld", "thesis-officeworld"):
        assert get_preset(preset).hyper(algo) == get_preset(preset).hyper(twin)


def test_learning_machine_builds_the_trap_state_cra_and_the_longest_potential():
    machine, pot = learning_machine(_task(), False, "rs-cra-longest", 1.0, 1.0, -1.0, 100)
    assert machine.name == "anbcn_trap" and pot.name == "rs-cra-longest"
    assert pot(machine.state_index("u0"), (0,)) == -199.0


@pytest.mark.parametrize("gamma", [0.9, 0.99])
def test_shaping_keeps_the_optimal_policy_of_an_exactly_solved_mdp(gamma):
    """The trap-state CRA's configurations within H as a deterministic MDP (labels = actions):
    Q* of the shaped rewards is Q* - Φ(s) (Ng et al. 1999), so the greedy actions agree."""
    h = 9
    trap = trap_state_machine(_task())
    rm = emulate(trap, h)
    const = np.array([r.constant for r in rm.cra.rewards])
    reward, nxt = const[rm.reward_id], rm.next_state
    phi = rs_cra_longest_potential(_task(), h).phi(rm.states, rm.counters)
    shaped = reward + gamma * np.where(rm.terminal[nxt], 0.0, phi[nxt]) - phi[:, None]
    q = reward + gamma * value_iteration(nxt, reward, rm.terminal, gamma)[nxt]
    qs = shaped + gamma * value_iteration(nxt, shaped, rm.terminal, gamma)[nxt]
    live = ~rm.terminal
    np.testing.assert_allclose(qs[live], (q - phi[:, None])[live], atol=1e-8)
    best = np.isclose(q, q.max(axis=1, keepdims=True), atol=1e-9)
    best_s = np.isclose(qs, qs.max(axis=1, keepdims=True), atol=1e-9)
    assert np.array_equal(best[live], best_s[live])
    assert np.ptp(shaped[live]) > 10  # the shaping is not trivial: it pays ~2H for B


def test_lockstep_and_process_agents_learn_the_same_q_with_the_longest_potential():
    lockstep_tests.test_same_transitions_give_the_single_learners_q("cql+rs-longest")
    lockstep_tests.test_same_transitions_give_the_single_learners_option_q("hcra+rs-longest", {})


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["lockstep", "process"])
def test_cra_train_runs_the_longest_variants(tmp_path, capsys, engine):
    out = tmp_path / "o"
    rc = main(["train", str(ANBCN), "--env", "LetterWorldMarkov-v0", "--algo", ",".join(LONGEST),
               "--preset", "thesis-letterworld", "--steps", "1500", "--seeds", "2",
               "--eval-every", "500", "--eval-episodes", "2", "--engine", engine,
               "--workers", "1", "--quiet", "--out", str(out)])
    assert rc == 0, capsys.readouterr().err
    config = json.loads((out / "config.json").read_text())
    assert config["algos"] == list(LONGEST) and config["hypers"]["cql+rs-longest"]["gamma"] == 1
    for algo in LONGEST:
        assert len(list((out / algo).glob("seed_*.json"))) == 2


def test_a_misspelt_variant_is_one_line_with_a_suggestion(tmp_path, capsys):
    rc = main(["train", str(ANBCN), "--env", "LetterWorld-v0", "--algo", "cql+rs-longst",
               "--steps", "100", "--quiet", "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and len(err.splitlines()) == 1 and "cql+rs-longest" in err
