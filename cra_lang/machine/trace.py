"""Label traces: the text `cra simulate --trace` reads, and a machine stepped through one.

One home for both, so that `cra simulate`, the notebook stepper (`cra_lang.view`) and the
tests of `cra view`'s page read a trace and step it the same way.  A token is '-' (no
proposition holds) or declared propositions joined by '+'.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from cra_lang.lang.alphabet import Alphabet
from cra_lang.machine.machine import Machine


class TraceError(ValueError):
    """A trace token that is not a label of the machine."""


class FeatureRewardError(ValueError):
    """A step fired a reward term over features, which a label trace cannot give."""


def parse_trace(alphabet: Alphabet, trace: str) -> list[int]:
    """Label indices of a trace; TraceError names the first bad token and why."""
    labels = []
    for pos, tok in enumerate(trace.split(), 1):
        seen: set[str] = set()
        for part in tok.split("+") if tok != "-" else ():
            if part and part in seen:
                raise TraceError(f"trace token {pos} {tok!r}: proposition {part!r} is named "
                                 f"twice")
            seen.add(part)
        try:
            labels.append(alphabet.parse_token(tok))
        except ValueError as err:
            raise TraceError(f"trace token {pos} {tok!r}: {err}") from None
    return labels


@dataclass(frozen=True)
class Step:
    """One step of a trace: the configuration after it and what the transition paid.

    `reward` is None when the transition's reward is a term over features (a label trace has
    none); `reward_id` indexes `Machine.rewards` either way, `rule` indexes `Machine.rules`.
    """

    label: int
    state: int
    counters: tuple[int, ...]
    reward: float | None
    reward_id: int
    rule: int
    terminal: bool


def run_trace(m: Machine, labels: Sequence[int], *, feature_terms: bool = False
              ) -> tuple[list[Step], int]:
    """Step from the initial configuration; stop at a terminal state.

    Returns the steps and how many labels were left when a terminal state was reached.  A
    reward term over features raises FeatureRewardError unless `feature_terms`, which records
    it as `reward=None` (state and counters never depend on features).
    """
    u, c = m.initial()
    rule_ids, reward_ids = m.rule_id.reshape(-1), m.reward_id.reshape(-1)
    steps: list[Step] = []
    for i, lab in enumerate(labels):
        cell = int(m.cell(u, lab, int(m.zero_pattern(c))))
        rid = int(reward_ids[cell])
        if m.rewards[rid].is_constant or not feature_terms:
            try:
                nu, nc, r = m.step(u, c, lab)
            except ValueError as err:  # Reward.__call__ without features
                raise FeatureRewardError(f"step {i + 1}: {err}") from None
            reward: float | None = r
        else:
            nu, nc = _step_without_reward(m, u, c, lab)
            reward = None
        steps.append(Step(lab, nu, nc, reward, rid, int(rule_ids[cell]),
                          bool(m.terminal[nu])))
        u, c = nu, nc
        if m.terminal[u]:
            return steps, len(labels) - i - 1
    return steps, 0


def _step_without_reward(m: Machine, u: int, c: tuple[int, ...], lab: int
                         ) -> tuple[int, tuple[int, ...]]:
    import numpy as np

    ns, nc, _, _ = m.step_batch(np.array([u]), np.array([c]), lab, with_rewards=False)
    return int(ns[0]), tuple(int(x) for x in nc[0])
