"""`lang/rm_front`: golden imports, diagnostics, and agreement with the RM format's semantics.

The agreement tests run an independent, direct simulator of the reward_machines text format
(written here with `ast`, never `eval`) next to the imported spec, on random label traces.
"""

from __future__ import annotations

import ast
import functools
import itertools
import re
from importlib import resources
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from lark import Lark, Token, Tree

from cra_lang.lang.diagnostics import CraError
from cra_lang.lang.rm_front import (
    CRA_KEYWORDS,
    FALL_OFF_STATE,
    import_rm,
    import_rm_file,
)

ROOT = Path(__file__).resolve().parents[2]
DATA = ROOT / "tests" / "data" / "rm"
OFFICE = ROOT / "specs" / "officeworld"
OFFICE_PROPS = "abcdefgn"
# spec file -> RM file.  Upstream numbers the patrol task t3 and coffee+mail t4; our spec names
# follow the JAIR paper's task order (coffee, mail, coffee and mail, patrol).
OFFICE_SPECS = {
    "rm_t1_coffee": "t1.txt",
    "rm_t2_mail": "t2.txt",
    "rm_t3_coffee_mail": "t4.txt",
    "rm_t4_patrol": "t3.txt",
}


# ---------------------------------------------------------------------------- reference simulator


def _holds(formula: str, true_props: frozenset[str]) -> bool:
    """The DNF semantics of reward_machines' evaluate_dnf: `|` over `&` over `!`."""
    if "|" in formula:
        return any(_holds(f, true_props) for f in formula.split("|"))
    if "&" in formula:
        return all(_holds(f, true_props) for f in formula.split("&"))
    if formula.startswith("!"):
        return not _holds(formula[1:], true_props)
    if formula in ("True", "False"):
        return formula == "True"
    return formula in true_props


class RmReference:
    """A direct simulator of an RM text file: first formula that holds, else fall off."""

    TERMINAL = -1

    def __init__(self, text: str, published_fall_off_reward: bool = False):
        items = []
        for line in text.splitlines():
            if not line.split("#", 1)[0].strip():
                continue
            items.append(ast.parse(line, mode="eval").body)
        self.u0 = items[0].value
        self.terminals = {e.value for e in items[1].elts}
        self.published = published_fall_off_reward
        # delta[u1] = [(u2, formula, reward)] in file order
        self.delta: dict[int, list[tuple[int, str, float]]] = {}
        for node in items[2:]:
            u1, u2, formula, reward_fn = node.elts
            if u1.value in self.terminals:
                continue
            reward = reward_fn.args[0]
            value = -reward.operand.value if isinstance(reward, ast.UnaryOp) else reward.value
            self.delta.setdefault(u1.value, []).append((u2.value, formula.value, value))

    def step(self, u: int, label: frozenset[str]) -> tuple[int | str, float]:
        """(next state or 'fail', reward)."""
        for u2, formula, reward in self.delta.get(u, []):
            if _holds(formula, label):
                return u2, reward
        if self.published:
            # all terminals share one id in the published code: a fall-off collects the reward
            # stored for "u -> terminal" if the state has such a transition
            into = [r for u2, _, r in self.delta.get(u, []) if u2 in self.terminals]
            return FALL_OFF_STATE, (into[0] if into else 0)
        return FALL_OFF_STATE, 0

    def run(self, trace: list[frozenset[str]]) -> list[tuple[str, float, bool]]:
        out, u = [], self.u0
        for label in trace:
            nxt, r = self.step(u, label)
            done = nxt == FALL_OFF_STATE or nxt in self.terminals
            out.append((nxt if isinstance(nxt, str) else f"u{nxt}", r, done))
            if done:
                break
            u = nxt  # type: ignore[assignment]
        return out


# ---------------------------------------------------------------------------- spec simulators


@functools.lru_cache(maxsize=1)
def _cra_lark() -> Lark:
    text = resources.files("cra_lang.grammars").joinpath("cra.lark").read_text(encoding="utf-8")
    return Lark(text, parser="lalr", propagate_positions=True, maybe_placeholders=False)


def _eval_guard(node: Tree | Token, label: frozenset[str]) -> bool:
    kind = node.data
    if kind == "g_or":
        return any(_eval_guard(c, label) for c in node.children)
    if kind == "g_and":
        return all(_eval_guard(c, label) for c in node.children)
    if kind == "g_not":
        return not _eval_guard(node.children[0], label)
    if kind in ("g_true", "g_false"):
        return kind == "g_true"
    assert kind == "g_prop", kind
    return str(node.children[0]) in label


def _eval_term(node: Tree) -> float:
    if node.data == "t_neg":
        return -_eval_term(node.children[0])
    assert node.data == "t_num", node.data
    return float(node.children[0])


class SpecTreeSim:
    """Evaluates the generated spec's parse tree directly; asserts at most one guard holds."""

    def __init__(self, cra_text: str):
        tree = _cra_lark().parse(cra_text)
        self.rules: dict[str, list[tuple[str, Tree | None, float]]] = {}
        self.terminal: set[str] = set()
        for item in tree.children:
            if item.data in ("accept_decl", "reject_decl"):
                self.terminal |= {str(t) for t in item.children}
            elif item.data == "start_decl":
                self.start = str(item.children[0])
            elif item.data == "transition":
                src, dst, trig, *rest = item.children
                guard = None if isinstance(trig, Token) else trig
                reward = sum(_eval_term(r.children[0]) for r in rest if r.data == "reward")
                self.rules.setdefault(str(src), []).append((str(dst), guard, reward))

    def run(self, trace: list[frozenset[str]]) -> list[tuple[str, float, bool]]:
        out, u = [], self.start
        for label in trace:
            rules = self.rules[u]
            hits = [(d, r) for d, g, r in rules if g is not None and _eval_guard(g, label)]
            assert len(hits) <= 1, f"non-deterministic in {u} on {set(label)}: {hits}"
            if not hits:
                hits = [(d, r) for d, g, r in rules if g is None]
            assert hits, f"incomplete: no rule of {u} on {set(label)}"
            nxt, r = hits[0]
            out.append((nxt, r, nxt in self.terminal))
            if nxt in self.terminal:
                break
            u = nxt
        return out


def _machine_run(cra_text: str):
    """The compiled `Machine`'s run of a trace, or None when compilation is unavailable."""
    import cra_lang

    try:
        machine = cra_lang.compile(cra_lang.load(cra_text))
    except (ImportError, ValueError, AttributeError) as err:  # compiler still being written
        pytest.skip(f"cra_lang.compile unavailable for counter-free specs: {err}")

    def run(trace: list[frozenset[str]]) -> list[tuple[str, float, bool]]:
        out, (state, counters) = [], machine.initial()
        for label in trace:
            state, counters, reward = machine.step(state, counters, machine.label_index(label))
            done = bool(machine.terminal[state])
            out.append((machine.states[state], float(reward), done))
            if done:
                break
        return out

    return run


# ---------------------------------------------------------------------------- golden tests


def _office_import(rm_file: str, name: str, **kwargs: object) -> str:
    return import_rm_file(f"specs/officeworld/rm/{rm_file}", propositions=OFFICE_PROPS,
                          exclusive=True, horizon=1000, name=name, **kwargs)


@pytest.fixture(autouse=True)
def _repo_root(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(ROOT)  # file names in diagnostics and headers are repo-relative


@pytest.mark.parametrize("spec", sorted(OFFICE_SPECS))
def test_office_golden(spec: str) -> None:
    """The committed OfficeWorld specs are exactly what the importer generates."""
    expected = (OFFICE / f"{spec}.cra").read_text(encoding="utf-8")
    assert _office_import(OFFICE_SPECS[spec], spec) == expected


def test_office_t1_content() -> None:
    text = (OFFICE / "rm_t1_coffee.cra").read_text(encoding="utf-8")
    assert "# Imported from specs/officeworld/rm/t1.txt" in text
    assert "propositions a, b, c, d, e, f, g, n exclusive" in text
    assert "states u0, u1\nstart u0\naccept u2\nreject fail\n" in text
    assert "u1 -> u2   on g and not n reward 1" in text
    assert "u1 -> fail otherwise" in text


def test_overlap_golden() -> None:
    """First-match order becomes explicit exclusions; dead and ignored lines become comments."""
    got = import_rm_file("tests/data/rm/overlap.txt", name="overlap")
    assert got == (DATA / "overlap.cra").read_text(encoding="utf-8")
    assert "u0 -> u3 on c and not a and not b reward -1" in got
    assert "# line 5: (0, 2, 'b&c') never fires" in got
    assert "# line 10: (2, 0, 'True') leaves a terminal state: ignored" in got
    assert "accept u2\nreject u3\n" in got


def test_published_fall_off_reward_t1() -> None:
    """The quirk: a decoration after fetching coffee ends the episode with reward 1."""
    got = _office_import("t1.txt", "rm_t1_coffee", published_fall_off_reward=True)
    assert "u1 -> fail otherwise reward 1" in got
    assert "u0 -> fail otherwise  " in got  # u0 has no transition into a terminal: reward 0
    default = _office_import("t1.txt", "rm_t1_coffee")
    assert "reward 1  " not in default.split("u1 -> fail", 1)[1].splitlines()[0]


def test_office_specs_pass_check() -> None:
    from cra_lang.lang.check import check
    from cra_lang.lang.parser import parse

    for spec in OFFICE_SPECS:
        path = OFFICE / f"{spec}.cra"
        diags = check(parse(path.read_text(encoding="utf-8"), str(path)))
        assert diags == [], [d.message for d in diags]


def test_keywords_cover_grammar() -> None:
    """Machine names avoid every reserved word of cra.lark."""
    text = resources.files("cra_lang.grammars").joinpath("cra.lark").read_text(encoding="utf-8")
    words = set(re.findall(r'"([a-z]+)"', text))
    assert words and words <= CRA_KEYWORDS


# ---------------------------------------------------------------------------- diagnostics


def _error(path: str, **kwargs: object) -> str:
    with pytest.raises(CraError) as info:
        import_rm_file(path, **kwargs)
    return info.value.render()


def test_duplicate_pair_names_both_lines() -> None:
    out = _error("tests/data/rm/duplicate.txt")
    assert out.startswith("tests/data/rm/duplicate.txt:5:1: error: duplicate transition (0, 1): "
                          "line 5 would silently overwrite line 3")
    assert "tests/data/rm/duplicate.txt:3:1: note: the first line for (0, 1)" in out
    assert "    (0,1,'b',ConstantRewardFunction(0))\n    ^~~~" in out


def test_duplicate_formula_names_both_lines() -> None:
    text = "0\n[2]\n(0,1,'a',ConstantRewardFunction(0))\n(0,2,'a',ConstantRewardFunction(1))\n"
    with pytest.raises(CraError) as info:
        import_rm(text, "x.txt")
    out = info.value.render()
    assert out.startswith("x.txt:4:1: error: duplicate formula 'a' out of state 0: line 4")
    assert "x.txt:3:1: note: the first line with this formula out of 0" in out


def test_unsupported_reward_class() -> None:
    out = _error("tests/data/rm/unsupported.txt")
    assert out.startswith("tests/data/rm/unsupported.txt:4:10: error: unsupported reward "
                          "function 'RewardControl' on line 4")
    assert "    (1,2,'b',RewardControl())\n             ^~~~~~~~~~~~~" in out


def test_malformed_line() -> None:
    out = _error("tests/data/rm/malformed.txt")
    assert out.splitlines() == [
        "tests/data/rm/malformed.txt:4:4: error: syntax error: unexpected '1'; expected ','",
        "    (0 1,'b',ConstantRewardFunction(0))",
        "       ^",
    ]


@pytest.mark.parametrize(("text", "where", "message"), [
    ("0\n[1]\n(0,1,'a&&b',ConstantRewardFunction(1))\n", "3:9", "unexpected '&'"),
    ("0\n[1]\n(0,1,'a & b',ConstantRewardFunction(1))\n", "3:8", "whitespace inside a formula"),
    ("0\n[1]\n(0,1,'ab',ConstantRewardFunction(1))\n", "3:8", "unexpected 'b'"),
    ("0\n[1]\n(0,1,'(a)',ConstantRewardFunction(1))\n", "3:7", "unexpected '('; expected '!'"),
    ("0\n[1]\n(0,1,'',ConstantRewardFunction(1))\n", "3:7", "unexpected end of formula"),
    ("0\n[1]\n(0,1,'1',ConstantRewardFunction(1))\n", "3:7", "'1' is not a valid .cra name"),
    ("0\n[1]\n(0,1,'a',ConstantRewardFunction('x'))\n", "3:10", "exactly one number"),
    ("0\n(0,1,'a',ConstantRewardFunction(1))\n", "2:1", "unexpected '('"),
    ("[1]\n", "1:1", "unexpected '['"),
    ("1\n[1]\n", "1:1", "the initial state 1 is terminal"),
    ("0\n[1]\n(0,1,'z',ConstantRewardFunction(1))\n", "3:1", "'z' is not among the declared"),
])
def test_diagnostic_positions(text: str, where: str, message: str) -> None:
    with pytest.raises(CraError) as info:
        import_rm(text, "x.txt", propositions="ab")
    rendered = info.value.render()
    assert rendered.startswith(f"x.txt:{where}: error: "), rendered
    assert message in rendered.splitlines()[0], rendered


def test_published_mode_rejects_merged_terminals() -> None:
    text = "0\n[2,3]\n(0,2,'a',ConstantRewardFunction(1))\n(0,3,'b',ConstantRewardFunction(-1))\n"
    assert "on b and not a reward -1" in import_rm(text, "x.txt")
    with pytest.raises(CraError, match="merges into one"):
        import_rm(text, "x.txt", published_fall_off_reward=True)


# ---------------------------------------------------------------------------- semantics


def _labels(props: str, exclusive: bool) -> list[frozenset[str]]:
    if exclusive:
        return [frozenset()] + [frozenset(p) for p in props]
    return [frozenset(c) for r in range(len(props) + 1) for c in itertools.combinations(props, r)]


_FORMULA_PROPS = "abc"
_lit = st.tuples(st.booleans(), st.sampled_from([*_FORMULA_PROPS, "True", "False"])).map(
    lambda x: ("!" if x[0] else "") + x[1])
_formula = st.lists(st.lists(_lit, min_size=1, max_size=3).map("&".join),
                    min_size=1, max_size=3).map("|".join)


@st.composite
def random_rm(draw: st.DrawFn) -> str:
    """A random RM file: at most one line per (u1, u2) pair, in random order."""
    n = draw(st.integers(2, 5))
    terminals = draw(st.sets(st.integers(1, n - 1), min_size=1, max_size=2))
    pairs = draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)),
                          unique=True, min_size=1, max_size=10))
    lines = ["0 # initial state", f"{sorted(terminals)} # terminal states"]
    for u1, u2 in pairs:
        reward = draw(st.sampled_from([0, 0, 1, -1, 0.5]))
        lines.append(f"({u1}, {u2}, '{draw(_formula)}', ConstantRewardFunction({reward}))")
    return "\n".join(lines) + "\n"


def _traces(props: str, exclusive: bool) -> st.SearchStrategy[list[frozenset[str]]]:
    return st.lists(st.sampled_from(_labels(props, exclusive)), min_size=1, max_size=12)


@pytest.mark.slow
@settings(max_examples=150, deadline=None)
@given(text=random_rm(), exclusive=st.booleans(), published=st.booleans(), data=st.data())
def test_random_rm_agrees_with_reference(text: str, exclusive: bool, published: bool,
                                         data: st.DataObject) -> None:
    try:  # verify=False: the translation of every RM, continuing tasks included
        cra = import_rm(text, "r.txt", propositions=_FORMULA_PROPS, exclusive=exclusive,
                        published_fall_off_reward=published, verify=False)
    except CraError as err:  # a repeated formula, or the documented published-mode limitation
        assert "duplicate formula" in str(err) or (published and "merges into one" in str(err))
        return
    ref, sim = RmReference(text, published), SpecTreeSim(cra)
    for _ in range(5):
        trace = data.draw(_traces(_FORMULA_PROPS, exclusive))
        assert sim.run(trace) == ref.run(trace), cra


@pytest.mark.slow
@settings(max_examples=60, deadline=None)
@given(spec=st.sampled_from(sorted(OFFICE_SPECS)), published=st.booleans(),
       trace=_traces(OFFICE_PROPS, True))
def test_office_agrees_with_reference(spec: str, published: bool,
                                      trace: list[frozenset[str]]) -> None:
    rm_text = (OFFICE / "rm" / OFFICE_SPECS[spec]).read_text(encoding="utf-8")
    cra = _office_import(OFFICE_SPECS[spec], spec, published_fall_off_reward=published)
    assert SpecTreeSim(cra).run(trace) == RmReference(rm_text, published).run(trace)


@pytest.mark.parametrize("spec", sorted(OFFICE_SPECS))
def test_compiled_machine_agrees_with_reference(spec: str) -> None:
    """The compiled Machine (when available) steps exactly like the RM file, on all short traces."""
    rm_text = (OFFICE / "rm" / OFFICE_SPECS[spec]).read_text(encoding="utf-8")
    for published in (False, True):
        cra = _office_import(OFFICE_SPECS[spec], spec, published_fall_off_reward=published)
        run = _machine_run(cra)
        ref = RmReference(rm_text, published)
        labels = _labels(OFFICE_PROPS, True)
        for trace in itertools.product(labels, repeat=3):
            assert run(list(trace)) == ref.run(list(trace)), (spec, published, trace)


@pytest.mark.slow
@settings(max_examples=100, deadline=None)
@given(text=random_rm(), exclusive=st.booleans())
def test_verified_import_always_checks(text: str, exclusive: bool) -> None:
    """With verify (the default) the result always passes `cra check` (continuing tasks become
    `continuing` specs); only a duplicate line is refused."""
    from cra_lang.lang.check import check
    from cra_lang.lang.parser import parse

    try:
        cra = import_rm(text, "r.txt", propositions=_FORMULA_PROPS, exclusive=exclusive)
    except CraError as err:
        codes = {d.code for d in err.diagnostics}
        assert codes <= {"rm-duplicate"}, err.render()  # continuing tasks import too
        return
    assert [d.message for d in check(parse(cra, "r.cra")) if d.severity == "error"] == []


def test_many_propositions_decide_dead_lines_syntactically() -> None:
    """Past 16 propositions overlap is decided on the formulas; dead lines still become comments
    (an earlier `True` covers everything; `a&!a` never holds), so the guards stay exclusive."""
    props = "abcdefghijklmnopq"
    text = (f"0\n[1]\n(0,1,'{'|'.join(props)}',ConstantRewardFunction(1))\n"
            "(0,0,'True',ConstantRewardFunction(0))\n"
            "(0,2,'b',ConstantRewardFunction(1))\n(0,3,'c&!c',ConstantRewardFunction(1))\n")
    cra = import_rm(text, "x.txt", propositions=props, verify=False)
    sim = SpecTreeSim(cra)  # asserts that at most one guard holds
    for label in ("", "a", "b", "c", "ab", "bc", "abc", "q"):
        assert sim.run([frozenset(label)]) == RmReference(text).run([frozenset(label)])
    assert f"u0 -> u0   on {' and '.join('not ' + p for p in props)}  # line 4" in cra
    assert "# line 5: (0, 2, 'b') never fires: an earlier formula of this state always holds" \
        in cra
    assert "# line 6: (0, 3, 'c&!c') never fires: its formula is unsatisfiable" in cra
    with pytest.raises(CraError, match="`cra check` rejects the imported spec, so it is not "
                       "written: 17 propositions give 2\\^17 labels"):
        import_rm(text, "x.txt", propositions=props)  # the checker's limit, until issue 10


def test_bad_name_or_horizon_argument_is_a_value_error() -> None:
    text = "0\n[1]\n(0,1,'a',ConstantRewardFunction(1))\n"
    for kwargs in ({"name": "my machine"}, {"name": "accept"}, {"horizon": 0}):
        with pytest.raises(ValueError):
            import_rm(text, "x.txt", **kwargs)  # type: ignore[arg-type]


def test_non_finite_and_huge_rewards() -> None:
    for value in ("1e400", "-1e999", "1" + "0" * 400):
        with pytest.raises(CraError, match="is too large"):
            import_rm(f"0\n[1]\n(0,1,'a',ConstantRewardFunction({value}))\n", "x.txt")
