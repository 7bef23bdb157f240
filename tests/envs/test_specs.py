"""The shipped specs fit their environments and are achievable by the scripted policies.

Independent of the compiler on purpose: the specs are parsed with the grammar alone and run by
a tiny test-local interpreter of the parse tree, so an env/spec mismatch shows up here even
while the machine runtime changes.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import lark
import numpy as np
import pytest

from cra_lang.envs import LetterWorld, OfficeWorldMail, PuckWorld
from cra_lang.envs.base import DOWN, UP

ROOT = Path(__file__).resolve().parents[2]
PARSER = lark.Lark((ROOT / "grammars" / "cra.lark").read_text(), parser="lalr")


class MiniCRA:
    """Just enough of the .cra semantics to replay a label trace."""

    def __init__(self, path: Path) -> None:
        tree = PARSER.parse(path.read_text())
        self.props: list[str] = []
        self.exclusive = False
        self.features: dict[str, tuple[int | None, float, float]] = {}
        self.init: dict[str, int] = {}
        self.rules: dict[str, list[tuple[str, Any, list, Any]]] = {}
        self.accept: set[str] = set()
        self.reject: set[str] = set()
        for item in tree.children:
            kind = item.data
            if kind == "propositions_decl":
                self.props = [str(t) for t in item.children if t.type == "NAME"]
                self.exclusive = any(t.type == "EXCLUSIVE" for t in item.children)
            elif kind == "counters_decl":
                for decl in item.children:
                    self.init[str(decl.children[0])] = (
                        int(decl.children[1]) if len(decl.children) > 1 else 0
                    )
            elif kind == "features_decl":
                for decl in item.children:
                    name, *rest = decl.children
                    dim = int(rest[0]) if len(rest) == 3 else None
                    low, high = (float(r.children[0]) for r in rest[-2:])
                    self.features[str(name)] = (dim, low, high)
            elif kind == "start_decl":
                self.start = str(item.children[0])
            elif kind == "accept_decl":
                self.accept = {str(t) for t in item.children}
            elif kind == "reject_decl":
                self.reject = {str(t) for t in item.children}
            elif kind == "transition":
                src, dst, trigger, *rest = item.children
                update = next((r for r in rest if r.data == "update"), None)
                reward = next((r for r in rest if r.data == "reward"), None)
                ops = [] if update is None else [
                    (str(a.children[0]), (1 if a.children[1] == "+=" else -1)
                     * int(a.children[2])) for a in update.children
                ]
                self.rules.setdefault(str(src), []).append(
                    (str(dst), trigger, ops, None if reward is None else reward.children[0])
                )

    def guard(self, g: Any, labels: frozenset[str], counters: dict[str, int]) -> bool:
        if isinstance(g, lark.Token):  # OTHERWISE
            return False
        k = g.data
        if k == "g_or":
            return any(self.guard(c, labels, counters) for c in g.children)
        if k == "g_and":
            return all(self.guard(c, labels, counters) for c in g.children)
        if k == "g_not":
            return not self.guard(g.children[0], labels, counters)
        if k in ("g_true", "g_false"):
            return k == "g_true"
        if k == "g_prop":
            return str(g.children[0]) in labels
        name, op, value = g.children
        return (counters[str(name)] == int(value)) == (op == "==")

    def term(self, t: Any, feats: dict[str, np.ndarray]) -> Any:
        k = t.data
        args = [self.term(c, feats) for c in t.children if isinstance(c, lark.Tree)]
        if k == "t_num":
            return float(t.children[0])
        if k == "t_feature":
            return feats[str(t.children[0])]
        if k == "t_neg":
            return -args[0]
        if k == "t_call" and str(t.children[0]) == "dist":
            return float(np.linalg.norm(args[0] - args[1]))
        raise NotImplementedError(k)

    def run(self, trace: list[tuple[frozenset[str], dict]]) -> tuple[str, float]:
        """Replay (labels, features) pairs; returns the final state and the return."""
        state, counters, ret = self.start, dict(self.init), 0.0
        for labels, feats in trace:
            rules = self.rules[state]
            hits = [r for r in rules if self.guard(r[1], labels, counters)]
            assert len(hits) <= 1, (state, labels, counters)
            if not hits:
                hits = [r for r in rules if isinstance(r[1], lark.Token)]
                assert len(hits) == 1, (state, labels, counters)
            dst, _, ops, reward = hits[0]
            for name, delta in ops:
                counters[name] += delta
            ret += 0.0 if reward is None else self.term(reward, feats)
            state = dst
            if state in self.accept | self.reject:
                break
        return state, ret


SPECS = {
    "letterworld/anbcn.cra": LetterWorld,
    "officeworld/mail_coffee.cra": OfficeWorldMail,
    "puckworld/t1t2t3_sparse.cra": PuckWorld,
    "puckworld/t1t2t3_dense.cra": PuckWorld,
    "puckworld/t1t2t3_dense_fail100.cra": PuckWorld,
    "puckworld/t1t2t3_dense_avoid.cra": PuckWorld,
}


@pytest.mark.parametrize("spec", sorted(SPECS))
def test_spec_matches_its_environment(spec: str) -> None:
    cra, env = MiniCRA(ROOT / "specs" / spec), SPECS[spec]
    assert set(cra.props) == set(env.propositions)
    assert env.exclusive or not cra.exclusive  # a spec may not assume more than the env
    for name, decl in cra.features.items():
        assert env.features[name] == decl


def _trace(env: Any, actions: list[int]) -> list[tuple[frozenset[str], dict]]:
    out = []
    for a in actions:
        info = env.step(a)[4]
        out.append((info["labels"], info.get("features", {})))
    return out


@pytest.mark.parametrize("n", [1, 2, 3])
def test_anbcn_is_achievable(n: int) -> None:
    from test_letterworld import bounce, path

    env = LetterWorld()
    env.reset(seed=0, options={"n": n})
    acts = [*bounce(env, env.a_cell, n), DOWN, UP]  # A^N, then the B that replaced A
    acts += path(env.a_cell, env.c_cell) + [DOWN, UP] * (n - 1)  # C^N
    acts += [DOWN]  # any step once n == 0 completes the task
    assert MiniCRA(ROOT / "specs/letterworld/anbcn.cra").run(_trace(env, acts)) == ("done", 1.0)


@pytest.mark.parametrize("mail", [1, 2, 3])
def test_mail_coffee_is_achievable_and_counts(mail: int) -> None:
    from test_officeworld import mail_script

    cra = MiniCRA(ROOT / "specs/officeworld/mail_coffee.cra")
    env = OfficeWorldMail()
    env.reset(seed=0, options={"mail": mail})
    assert cra.run(_trace(env, mail_script(mail))) == ("done", 1.0)
    # Telling the machine about one item too few: one coffee too many, so it fails.
    env.reset(seed=0, options={"mail": mail})
    labels = [s for s, _ in _trace(env, mail_script(mail)) if s]
    fewer = [s for i, s in enumerate(labels) if i != 0]  # drop the first item
    assert cra.run([(s, {}) for s in fewer])[0] == "fail"


@pytest.mark.parametrize("spec, reward", [("sparse", 1.0), ("dense", 100.0)])
def test_t1t2t3_is_achievable(spec: str, reward: float) -> None:
    from test_puckworld import _chase, _tracks_in_order

    seed = next(s for s in range(20) if _tracks_in_order(s))
    env = PuckWorld()
    env.reset(seed=seed)
    cra = MiniCRA(ROOT / f"specs/puckworld/t1t2t3_{spec}.cra")
    trace, phase, left = [], 0, 10
    for _ in range(1000):
        info = env.step(_chase(env, min(phase, 2)))[4]
        trace.append((info["labels"], info["features"]))
        if phase < 3 and f"T{phase + 1}" in info["labels"]:
            left -= 1
            if left == 0:
                phase, left = phase + 1, 10
        if phase == 3:
            break
    trace.append(trace[-1])  # the completion edge fires on the step after the last count
    state, ret = cra.run(trace)
    assert state == "done"
    if spec == "sparse":
        assert ret == reward
    else:
        assert reward - 1000 * np.sqrt(2) < ret < reward


def test_dense_avoid_charges_for_coming_close_to_what_fails() -> None:
    """The avoidance spec: -dist to the due target, plus 5 x the depth into each warning zone
    (0.2 around a target not yet due, 0.3 around the enemy); the dense spec's rewards else."""
    from cra_lang import load_machine

    m = load_machine(ROOT / "specs/puckworld/t1t2t3_dense_avoid.cra")
    u0, c0 = m.initial()
    far = np.array([0.95, 0.05])
    feats = {"agent": np.array([0.5, 0.5]), "t1": np.array([0.9, 0.8]),
             "t2": np.array([0.65, 0.5]), "t3": far, "enemy": np.array([0.5, 0.75])}
    _, _, r = m.step(u0, c0, m.label_index(()), feats)
    assert r == pytest.approx(-0.5 - 5 * (0.2 - 0.15) - 5 * (0.3 - 0.25))
    clear = {**feats, "t2": far, "enemy": np.array([0.05, 0.95])}
    _, _, r = m.step(u0, c0, m.label_index(()), clear)
    assert r == pytest.approx(-0.5)  # outside every zone: the dense spec's -dist alone
    _, _, r = m.step(u0, c0, m.label_index(("T2",)), feats)
    assert r == -10.0
