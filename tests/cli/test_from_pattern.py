"""`cra from-pattern`: written specs check, `cra simulate` agrees with the oracle, `cra diff`
shows the one-step difference to the thesis's A^N B C^N, and bad input is located."""

from __future__ import annotations

import itertools
import json
import random
from pathlib import Path

import pytest

from cra_lang.cli.main import main
from tests.lang.test_pattern import EXAMPLES, Example, prefixes

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(autouse=True)
def _repo_root(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)


def _write(tmp_path: Path, ex: Example, *flags: str) -> Path:
    out = tmp_path / "p.cra"
    assert main(["from-pattern", ex.pattern, "-o", str(out), "--exclusive",
                 "--propositions", ",".join(ex.letters), *flags]) == 0
    return out


def _verdict(ex: Example, trace: list[str]) -> str:
    """The oracle's verdict after the whole trace (or at the step it ends)."""
    members = ex.members(ex.word_len)
    alive = prefixes(members)
    word: tuple[str, ...] = ()
    for tok in trace:
        word = word if tok == "-" else (*word, tok)
        if word in members:
            return "accept"
        if word not in alive:
            return "reject"
    return "normal"


def _simulate(path: Path, trace: list[str], capsys) -> str:
    assert main(["simulate", str(path), "--trace", " ".join(trace), "--json"]) == 0
    steps = json.loads(capsys.readouterr().out)
    last = steps[-1]
    return "normal" if not last["terminal"] else (
        "accept" if last["reward"] == 1.0 else "reject")


@pytest.mark.parametrize("name", list(EXAMPLES))
def test_cra_simulate_agrees_with_the_oracle(name: str, tmp_path: Path, capsys) -> None:
    ex = EXAMPLES[name]
    path = _write(tmp_path, ex)
    capsys.readouterr()
    assert main(["check", str(path)]) == 0
    capsys.readouterr()
    rng = random.Random(name)
    members = sorted(m for m in ex.members(ex.word_len) if len(m) <= ex.prefix_len)
    traces = [list(m) for m in members[:4]]
    traces += [list(m[:-1]) for m in members[:2]]  # one step short: still open
    traces += [[rng.choice([*ex.letters, "-"]) for _ in range(rng.randint(1, 6))]
               for _ in range(8)]
    for trace in traces:
        assert _simulate(path, trace, capsys) == _verdict(ex, trace), trace


def test_diff_against_the_thesis_machine_shows_the_tautology_step(tmp_path: Path,
                                                                    capsys) -> None:
    out = _write(tmp_path, EXAMPLES["anbcn"], "--horizon", "100")
    capsys.readouterr()
    assert main(["diff", str(out), "specs/letterworld/anbcn.cra"]) == 1
    text = capsys.readouterr().out
    # the generated machine completes on the last C; the thesis's one step later
    assert "differ at step 3 (reward 1 vs 0; terminal True vs False" in text
    assert "--trace 'A B C'" in text


def test_writes_to_stdout_with_a_size_line(capsys) -> None:
    assert main(["from-pattern", "A^n B C^n", "--exclusive"]) == 0
    out, err = capsys.readouterr()
    assert out.startswith("# The language A^n B C^n") and "counters n\n" in out
    assert err.strip() == "A^n B C^n: 5 states, 1 counters, 11 transitions"


def test_ignore_and_reward_flags(tmp_path: Path) -> None:
    out = tmp_path / "o.cra"
    assert main(["from-pattern", "(a b){2}", "--ignore", "x", "--reward", "2.5", "-o",
                 str(out)]) == 0
    text = out.read_text()
    assert "propositions a, b, x\n" in text and "reward 2.5" in text
    assert "machine o\n" in text  # named after the output file


@pytest.mark.parametrize(("argv", "code", "message"), [
    (["A^n B | C^n"], 1, "<pattern>:1:7: error: '|' at the top level"),
    (["(a|a a)^n b^n"], 1, "<pattern>:1:1: error: the pattern cannot be counted"),
    (["a^n q^n", "--propositions", "a,b"], 1, "<pattern>:1:5: error: unknown proposition 'q'"),
    (["a^n b^n", "--name", "1x"], 2, "--name '1x'"),
    (["a^n b^n", "--horizon", "0"], 2, "--horizon 0"),
    (["a^n b^n", "--propositions", "a,b", "--ignore", "z"], 2, "--ignore z"),
    (["a^n b^n", "--reward", "nan"], 2, "--reward nan"),
])
def test_bad_input_is_one_located_message(argv: list[str], code: int, message: str,
                                          tmp_path: Path, capsys) -> None:
    out = tmp_path / "never.cra"
    assert main(["from-pattern", *argv, "-o", str(out)]) == code
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not out.exists()


@pytest.mark.slow
def test_every_accepted_small_pattern_writes_a_spec_that_checks(tmp_path: Path) -> None:
    """A sweep of small patterns: each is written and checks, or is refused with exit 1."""
    blocks = ["a", "a^n", "b^n", "(a|b)^n", "c", "c?", "(b c)^m", "a^m"]
    out = tmp_path / "s.cra"
    combos = [*itertools.permutations(blocks, 2), *itertools.permutations(blocks, 3)][::5]
    for combo in combos:
        code = main(["from-pattern", " ".join(combo), "-o", str(out), "--propositions", "a,b,c"])
        assert code in (0, 1), combo
        if code == 0:
            assert main(["check", "--werror", str(out)]) == 0, combo
            out.unlink()
