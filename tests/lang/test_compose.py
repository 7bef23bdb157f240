"""Composition (`lang/compose.py`): the product's behaviour is the combination of its parts'.

The law (docs/language.md "Composition"): on every label trace, the product pays at each step
the sum of the rewards of the parts that move on that step, and ends when the operators say so.
The reference below runs the parts' compiled machines separately through the machine API and
combines them by those rules; hypothesis draws the compositions and the traces.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import cra_lang
from cra_lang.analysis.equivalence import compare
from cra_lang.api import load_with_report
from cra_lang.lang import ir
from cra_lang.lang.check import check
from cra_lang.lang.compose import SEP, compose
from cra_lang.lang.diagnostics import CraError
from cra_lang.lang.parser import parse
from cra_lang.lang.printer import format_spec
from cra_lang.machine.machine import Machine

ROOT = Path(__file__).resolve().parents[2]

# Parts over one exclusive alphabet (their proposition sets differ; the union is exclusive).
EXCLUSIVE_PARTS = {
    "coffee": ROOT / "specs/compose/coffee.cra",
    "mail": ROOT / "specs/compose/mail.cra",
    "office": ROOT / "specs/compose/office.cra",
    "bb": ROOT / "specs/compose/b_twice.cra",
    "anbcn": ROOT / "specs/letterworld/anbcn.cra",
    "mailcoffee": ROOT / "specs/officeworld/mail_coffee.cra",
    "t3": ROOT / "specs/officeworld/rm_t3_coffee_mail.cra",
}

# Parts over full alphabets (several propositions may hold at once), with counters of the same
# local name, `otherwise` rules, a rejecting state and a fractional reward.
FULL_PARTS = {
    "pq": """machine pq
horizon 30
propositions p, q
counters c
states u0, u1
start u0
accept done
reject fail
u0 -> u0   on p and not q do c += 1 reward 0.5
u0 -> u1   on q and c != 0 reward 2
u0 -> fail on q and c == 0
u0 -> u0   otherwise
u1 -> done on p and q reward 1
u1 -> u1   otherwise
""",
    "qr": """machine qr
horizon 20
propositions q, r
counters c = 2
states w
start w
accept done
w -> w    on r and c != 0 do c -= 1 reward 1
w -> done on r and c == 0 reward 3
w -> w    otherwise
""",
    "rp": """machine rp
horizon 25
propositions r, p
states x0, x1
start x0
accept done
reject fail
x0 -> x1   on r and not p
x0 -> fail on r and p
x0 -> x0   otherwise
x1 -> done on p reward -1
x1 -> x1   otherwise
""",
}


@pytest.fixture(scope="module")
def parts_dir(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("parts")
    for alias, path in EXCLUSIVE_PARTS.items():
        shutil.copy(path, d / f"{alias}.cra")
    for alias, text in FULL_PARTS.items():
        (d / f"{alias}.cra").write_text(text, encoding="utf-8")
    return d


# ---------------------------------------------------------------------------- the reference


class _Leaf:
    """One part stepped through its own compiled machine."""

    def __init__(self, m: Machine):
        self.m = m
        self.u, self.c = m.initial()
        self.status = "running"

    def step(self, props: frozenset[str]) -> float:
        if self.status != "running":
            return 0.0  # a finished part stays in its terminal state and pays nothing
        label = self.m.alphabet.index(props & set(self.m.propositions))
        self.u, self.c, r = self.m.step(self.u, self.c, label)
        kind = self.m.kinds[self.u]
        self.status = "running" if kind == "normal" else kind
        return r


class _Op:
    def __init__(self, op: str, left, right):
        self.op, self.left, self.right = op, left, right
        self.status = "running"

    def step(self, props: frozenset[str]) -> float:
        if self.status != "running":
            return 0.0  # a finished composition stops its parts, running or not
        if self.op == "then":
            if self.left.status == "running":
                r = self.left.step(props)
                if self.left.status == "reject":
                    self.status = "reject"
                return r  # on accepting, the right part starts at the next step
            r = self.right.step(props)
            self.status = self.right.status
            return r
        r = self.left.step(props) + self.right.step(props)
        kinds = (self.left.status, self.right.status)
        if self.op == "and":
            self.status = ("reject" if "reject" in kinds else
                           "accept" if kinds == ("accept", "accept") else "running")
        else:
            self.status = ("accept" if "accept" in kinds else
                           "reject" if kinds == ("reject", "reject") else "running")
        return r


def _runner(tree, machines: dict[str, Machine]):
    if isinstance(tree, str):
        return _Leaf(machines[tree])
    op, args = tree
    acc = _runner(args[0], machines)
    for a in args[1:]:  # chains fold to the left
        acc = _Op(op, acc, _runner(a, machines))
    return acc


def reference_run(tree, machines: dict[str, Machine], trace: list[frozenset[str]]):
    """[(reward, status)] per step until the composition ends, from the parts alone."""
    top = _runner(tree, machines)
    out = []
    for props in trace:
        r = top.step(props)
        out.append((r, top.status))
        if top.status != "running":
            break
    return out


def product_run(m: Machine, trace: list[frozenset[str]]):
    out = []
    for u, _c, r in m.run(m.alphabet.index(p) for p in trace):
        kind = m.kinds[u]
        out.append((r, "running" if kind == "normal" else kind))
    return out


# ---------------------------------------------------------------------------- drawing compositions


def _text(tree, aliases: list[str]) -> str:
    def expr(t) -> str:
        if isinstance(t, str):
            return t
        op, args = t
        return "(" + f" {op} ".join(expr(a) for a in args) + ")"

    imports = "".join(f'import "{a}.cra" as {a}\n' for a in aliases)
    return f"{imports}machine composed = {expr(tree)}\n"


@st.composite
def trees(draw, pool: list[str]):
    n = draw(st.integers(1, 4))
    leaves = draw(st.permutations(pool))[:n]

    def build(items: list[str]):
        if len(items) == 1:
            return items[0]
        k = draw(st.integers(2, min(3, len(items))))
        cuts = sorted(draw(st.lists(st.integers(1, len(items) - 1), min_size=k - 1,
                                    max_size=k - 1, unique=True)))
        groups = [items[i:j] for i, j in zip([0, *cuts], [*cuts, len(items)], strict=True)]
        return (draw(st.sampled_from(["and", "or", "then"])), [build(g) for g in groups])

    return build(leaves)


def _machines(parts_dir: Path, names) -> dict[str, Machine]:
    return {a: cra_lang.load_machine(parts_dir / f"{a}.cra") for a in names}


def _labels(m: Machine) -> list[frozenset[str]]:
    return [m.alphabet.label(i) for i in range(m.alphabet.size)]


def _leaves(tree) -> list[str]:
    return [tree] if isinstance(tree, str) else [x for a in tree[1] for x in _leaves(a)]


def _check_law(parts_dir: Path, tree, seeds: list[int]) -> None:
    aliases = _leaves(tree)
    text = _text(tree, aliases)
    product = cra_lang.compile(cra_lang.load(text, file=str(parts_dir / "main.cra")))
    machines = _machines(parts_dir, aliases)
    labels = _labels(product)
    for seed in seeds:
        rng = np.random.default_rng(seed)
        trace = [labels[i] for i in rng.integers(0, len(labels), size=int(rng.integers(1, 40)))]
        got, want = product_run(product, trace), reference_run(tree, machines, trace)
        assert len(got) == len(want), (text, trace)
        for (rg, sg), (rw, sw) in zip(got, want, strict=True):
            assert sg == sw and rg == pytest.approx(rw), (text, trace, got, want)


SLOW = settings(max_examples=40, deadline=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])


@pytest.mark.slow
@SLOW
@given(tree=trees(list(EXCLUSIVE_PARTS)), seeds=st.lists(st.integers(0, 2**32 - 1),
                                                        min_size=8, max_size=8))
def test_product_reward_is_the_combination_of_the_parts_exclusive(parts_dir, tree, seeds):
    _check_law(parts_dir, tree, seeds)


@pytest.mark.slow
@SLOW
@given(tree=trees(list(FULL_PARTS)), seeds=st.lists(st.integers(0, 2**32 - 1),
                                                   min_size=8, max_size=8))
def test_product_reward_is_the_combination_of_the_parts_full_alphabet(parts_dir, tree, seeds):
    _check_law(parts_dir, tree, seeds)


@settings(max_examples=15, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(tree=trees(list(EXCLUSIVE_PARTS)))
def test_printed_product_rechecks_and_is_equivalent(parts_dir, tree):
    spec = cra_lang.load(_text(tree, _leaves(tree)), file=str(parts_dir / "main.cra"))
    printed = format_spec(spec)
    again = parse(printed, "<printed>")
    assert not [d for d in check(again) if d.severity != "note"], printed
    a, b = cra_lang.compile(spec), cra_lang.load_machine(printed)
    assert compare(a, b, 12).difference is None


# ---------------------------------------------------------------------------- the construction


def _compose_text(text: str, parts_dir: Path):
    return compose(parse(text, str(parts_dir / "main.cra")), text)


def test_names_are_namespaced_and_propositions_shared(parts_dir):
    c = _compose_text('import "anbcn.cra" as x\nimport "bb.cra" as y\nmachine z = x and y\n',
                      parts_dir)
    spec = c.spec
    assert [p.name for p in spec.propositions] == ["A", "B", "C"] and spec.exclusive
    assert [(k.name, k.initial) for k in spec.counters] == [(f"x{SEP}n", 0), (f"y{SEP}k", 1)]
    assert spec.start == f"x{SEP}u0{SEP}y{SEP}v0"
    assert not check(spec)


def test_otherwise_is_expanded_only_against_an_explicit_guard(parts_dir):
    spec = _compose_text('import "pq.cra" as a\nimport "qr.cra" as b\nmachine z = a and b\n',
                         parts_dir).spec
    start = [t for t in spec.transitions if t.source == spec.start]
    defaults = [t for t in start if t.guard is None]
    assert len(defaults) == 1 and defaults[0].target == spec.start
    negated = [t for t in start if t.guard is not None
               and any(isinstance(n, ir.GNot) for n in ir.walk(t.guard))]
    assert negated  # e.g. a's `on q and c != 0` meets b's otherwise: not (r and ...) ...
    assert not [d for d in check(spec) if d.severity == "error"]


def test_only_reachable_product_states_are_built(parts_dir):
    # `then`: mail's states are reached only through coffee's accepting state
    c = _compose_text('import "coffee.cra" as c\nimport "mail.cra" as m\nmachine z = c then m\n',
                      parts_dir)
    assert [s.name for s in c.spec.states] == [f"c{SEP}u0", f"m{SEP}u0", "done", "fail"]
    assert c.report.states == 4 and c.report.parts[0].states == 3


def test_horizon_rule_max_for_and_or_sum_for_then_explicit_wins(parts_dir):
    def horizon(expr: str, extra: str = "") -> int | None:
        text = ('import "pq.cra" as a\nimport "qr.cra" as b\nimport "rp.cra" as c\n'
                f"machine z = {expr}\n{extra}")
        return _compose_text(text, parts_dir).spec.horizon

    assert horizon("a and b") == 30 and horizon("b or c") == 25
    assert horizon("a then b then c") == 75 and horizon("(a or b) then c") == 55
    assert horizon("a then b", "horizon 7\n") == 7


def test_feature_rewards_are_summed(tmp_path):
    part = ("machine {n}\nhorizon 5\npropositions a, b exclusive\nfeatures d in [0, 1]\n"
            "states u\nstart u\naccept done\nu -> done on {p} reward {r}\nu -> u otherwise\n")
    (tmp_path / "x.cra").write_text(part.format(n="x", p="a", r="2 * d"), encoding="utf-8")
    (tmp_path / "y.cra").write_text(part.format(n="y", p="a or b", r="1 - d"),
                                    encoding="utf-8")
    text = 'import "x.cra" as x\nimport "y.cra" as y\nmachine both = x and y\n'
    m = cra_lang.compile(cra_lang.load(text, file=str(tmp_path / "both.cra")))
    u, c = m.initial()
    u, c, r = m.step(u, c, m.label_index(["a"]), {"d": np.array(0.25)})
    assert r == pytest.approx(2 * 0.25 + 1 - 0.25) and m.kinds[u] == "accept"


def test_nested_compositions_and_a_diamond(tmp_path, parts_dir):
    (tmp_path / "sub").mkdir()
    for a in ("coffee", "mail", "office"):
        shutil.copy(parts_dir / f"{a}.cra", tmp_path / "sub" / f"{a}.cra")
    (tmp_path / "sub" / "both.cra").write_text(
        'import "coffee.cra" as c\nimport "mail.cra" as m\nmachine both = c and m\n',
        encoding="utf-8")
    # both.cra and the top level import the same coffee.cra: a diamond, not a cycle
    text = ('import "sub/both.cra" as both\nimport "sub/office.cra" as office\n'
            'import "sub/coffee.cra" as coffee2\n'
            "machine top = (both then office) or coffee2\n")
    spec = cra_lang.load(text, file=str(tmp_path / "top.cra"))
    assert f"both{SEP}c{SEP}u0{SEP}m{SEP}u0{SEP}coffee2{SEP}u0" == spec.start
    m = cra_lang.compile(spec)
    run = product_run(m, [frozenset({"e"}), frozenset({"g"}), frozenset({"f"})])
    assert run == [(1.0, "running"), (0.0, "running"), (2.0, "accept")]  # coffee2 wins


# ---------------------------------------------------------------------------- located errors


def _error(text: str, parts_dir: Path) -> str:
    with pytest.raises(CraError) as err:
        cra_lang.load(text, file=str(parts_dir / "main.cra"))
    d = err.value.diagnostics[0]
    return f"{Path(d.location.file).name}:{d.location.line}:{d.location.column}: {d.message}"


def test_errors_are_located(parts_dir, tmp_path):
    assert _error('import "nope.cra" as a\nmachine z = a\n', parts_dir).startswith(
        "main.cra:1:8: cannot import 'nope.cra'")
    assert _error('import "coffee.cra" as a\nmachine z = a and b\n', parts_dir) == (
        "main.cra:2:19: unknown import alias 'b'")
    assert _error('import "coffee.cra" as a\nmachine z = a or a\n', parts_dir).startswith(
        "main.cra:2:18: name clash: 'a' is used twice")
    assert _error('import "a\\0b.cra" as a\nmachine z = a\n'.replace("\\0", "\0"),
                  parts_dir) == "main.cra:1:8: the file name in 'import' contains a NUL character"
    assert _error('import "" as a\nmachine z = a\n', parts_dir) == (
        "main.cra:1:8: empty file name in 'import'")
    assert _error('import "coffee.cra" as a\nmachine z = a\nstart u0\n', parts_dir).startswith(
        "main.cra:3:1: a composed spec cannot declare 'start'")
    (tmp_path / "self.cra").write_text('import "self.cra" as me\nmachine z = me\n',
                                       encoding="utf-8")
    with pytest.raises(CraError) as err:
        cra_lang.load(tmp_path / "self.cra")
    assert err.value.diagnostics[0].code == "import-cycle"
    assert str(err.value.diagnostics[0].location).endswith("self.cra:1:8")


def test_a_product_over_the_table_budget_is_a_located_error(tmp_path):
    # 2^12 labels per part, 12 counters across the parts: over the tables' budget
    props = ", ".join(f"p{i}" for i in range(12))
    for name in ("x", "y"):
        counters = ", ".join(f"c{i}" for i in range(6))
        (tmp_path / f"{name}.cra").write_text(
            f"machine {name}\npropositions {props}\ncounters {counters}\nstates u\nstart u\n"
            "accept done\nu -> done on p0 reward 1\nu -> u otherwise\n", encoding="utf-8")
    text = 'import "x.cra" as x\nimport "y.cra" as y\nmachine z = x and y\n'
    with pytest.raises(CraError) as err:
        cra_lang.load(text, file=str(tmp_path / "z.cra"))
    d = err.value.diagnostics[0]
    assert d.code == "table-budget" and d.location.file.endswith("z.cra")
    assert d.location.line == 3


def test_two_fifty_state_parts_compose(tmp_path):
    """The size the brief names (two 50-state specs); the time is measured in docs, not here."""
    for name, p in (("x", "a"), ("y", "b")):
        lines = [f"machine {name}", "horizon 200", "propositions a, b, c exclusive",
                 "states " + ", ".join(f"s{i}" for i in range(50)), "start s0",
                 "accept done", "reject fail"]
        for i in range(50):
            nxt = f"s{i + 1}" if i < 49 else "done"
            lines += [f"s{i} -> {nxt} on {p} reward 1", f"s{i} -> fail on c",
                      f"s{i} -> s{i} otherwise"]
        (tmp_path / f"{name}.cra").write_text("\n".join(lines) + "\n", encoding="utf-8")
    text = 'import "x.cra" as x\nimport "y.cra" as y\nmachine z = x and y\n'
    spec, report = load_with_report(text, file=str(tmp_path / "z.cra"))
    assert report.states == 50 * 50 + 50 + 50 + 2  # pairs, one part done, done, fail
    m = cra_lang.compile(spec)
    run = product_run(m, [frozenset({"a"})] * 50 + [frozenset({"b"})] * 50)
    assert sum(r for r, _ in run) == 100 and run[-1][1] == "accept"
