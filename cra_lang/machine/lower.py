"""IR -> Machine: fill the (state, label, zero-pattern) tables from the checked rules."""

from __future__ import annotations

import numpy as np

from cra_lang.lang import ir
from cra_lang.lang.alphabet import Alphabet
from cra_lang.lang.check import check
from cra_lang.lang.diagnostics import CraError
from cra_lang.lang.guards import GuardSpace
from cra_lang.lang.printer import format_guard
from cra_lang.lang.rewards import ZERO, Reward
from cra_lang.lang.terms import compile_reward
from cra_lang.machine.machine import Machine, Rule

SPARSE_LABELS = 4096  # exclusive alphabets from this size are filled label-sparsely


def lower(spec: ir.Spec) -> Machine:
    """Compile a spec; refuses (CraError) a spec with errors, since tables would be ambiguous.

    The tables are allocated only within `TABLE_BUDGET_BYTES`: `check` reports a spec whose
    tables would not fit as a located `table-budget` error, so it is refused here too.
    """
    errors = [d for d in check(spec) if d.severity == "error"]
    if errors:
        raise CraError(errors)
    alphabet = Alphabet(tuple(p.name for p in spec.propositions), spec.exclusive)
    counters = tuple(c.name for c in spec.counters)
    space = GuardSpace(alphabet, counters)
    states = tuple(s.name for s in spec.states)
    sidx = {s: i for i, s in enumerate(states)}
    cidx = {c: i for i, c in enumerate(counters)}
    features = {f.name: f for f in spec.features}
    n_u, (n_l, n_z), k = len(states), space.shape, len(counters)

    next_state = np.repeat(np.arange(n_u, dtype=np.int64), n_l * n_z).reshape(n_u, n_l, n_z)
    delta = np.zeros((n_u, n_l, n_z, k), dtype=np.int64)
    reward_id = np.zeros((n_u, n_l, n_z), dtype=np.int64)
    rule_id = np.full((n_u, n_l, n_z), -1, dtype=np.int64)

    rewards: list[Reward] = [ZERO]
    reward_of: dict[str, int] = {"0": 0}
    rules: list[Rule] = []
    covered = np.zeros((n_u, n_l, n_z), dtype=bool)
    ordered = ([t for t in spec.transitions if t.guard is not None]
               + [t for t in spec.transitions if t.guard is None])
    for t in ordered:
        u = sidx[t.source]
        mask = _fresh_inputs(space, t.guard, covered[u])
        rew = compile_reward(t.reward, features)
        rid = reward_of.get(rew.text)
        if rid is None:
            rid = reward_of[rew.text] = len(rewards)
            rewards.append(rew)
        r_index = len(rules)
        rules.append(Rule(u, sidx[t.target], format_guard(t.guard),
                          tuple((cidx[x.counter], x.amount) for x in t.updates), rid, t.loc.line))
        vec = np.zeros(k, dtype=np.int64)
        for x in t.updates:
            vec[cidx[x.counter]] = x.amount
        next_state[u][mask] = sidx[t.target]
        delta[u][mask] = vec
        reward_id[u][mask] = rid
        rule_id[u][mask] = r_index
        covered[u][mask] = True

    return Machine(
        name=spec.name or _stem(spec.file),
        alphabet=alphabet,
        counters=counters,
        initial_counters=np.array([c.initial for c in spec.counters], dtype=np.int64),
        states=states,
        kinds=tuple(s.kind for s in spec.states),
        start=sidx[spec.start],  # type: ignore[index]
        next_state=next_state,
        delta=delta,
        reward_id=reward_id,
        rule_id=rule_id,
        rewards=tuple(rewards),
        rules=tuple(rules),
        horizon=spec.horizon,
        features={f.name: (f.dim, f.low, f.high) for f in spec.features},
        continuing=spec.continuing is not None,
        success_return=(None if spec.continuing is None or spec.continuing.threshold is None
                        else float(spec.continuing.threshold)),  # type: ignore[arg-type]
        params={p.name: p.value for p in spec.params},
    )


def _fresh_inputs(space: GuardSpace, guard: ir.Guard | None,
                  covered: np.ndarray) -> tuple[np.ndarray, np.ndarray] | np.ndarray:
    """The cells [L, Z] of one state where `guard` holds and no earlier rule fired.

    For exclusive alphabets the guard is evaluated only on the labels it mentions plus one
    row for all the others (`GuardSpace.eval_exclusive`), and the cells come back as a pair
    of index arrays, so a state with thousands of one-proposition rules over a large alphabet
    costs O(rules × Z) plus one pass over Σ per rule that can fire on unmentioned labels.
    Below SPARSE_LABELS labels the dense mask is cheaper (fewer numpy calls per rule).
    """
    if guard is None or not space.alphabet.exclusive or space.shape[0] < SPARSE_LABELS:
        return space.eval(guard) & ~covered
    labels, rows, rest = space.eval_exclusive(guard)
    r, z = np.nonzero(rows & ~covered[labels])
    cells_l, cells_z = [labels[r]], [z]
    if rest.any():
        others = np.ones(covered.shape[0], dtype=bool)
        others[labels] = False
        ol, oz = np.nonzero(others[:, None] & rest[None, :] & ~covered)
        cells_l.append(ol)
        cells_z.append(oz)
    return np.concatenate(cells_l), np.concatenate(cells_z)


def _stem(file: str) -> str:
    name = file.rsplit("/", 1)[-1]
    return name[:-4] if name.endswith(".cra") else name
