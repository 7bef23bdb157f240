"""Environment labels (sets of propositions) to machine label indices, for every learner.

The product env, the tabular learners and greedy evaluation all read an environment's
`info["labels"]`; this is the one reader they share.
"""

from __future__ import annotations

from collections.abc import Iterable

from cra_lang.machine.machine import Machine


class LabelReader:
    """Maps an environment's label (a set of propositions) to a machine label index.

    Propositions the machine does not declare are dropped (they cannot change its behaviour);
    results are cached per distinct label set, which keeps the per-step cost a dict lookup.
    A label the alphabet cannot represent (two exclusive propositions at once) raises
    ValueError naming what the environment reported.
    """

    def __init__(self, machine: Machine):
        self.machine = machine
        self.known = frozenset(machine.propositions)
        self.cache: dict[frozenset[str], int] = {}

    def __call__(self, labels: Iterable[str]) -> int:
        key = labels if isinstance(labels, frozenset) else frozenset(labels)
        idx = self.cache.get(key)
        if idx is None:
            try:
                idx = self.machine.label_index(key & self.known)
            except ValueError as e:
                raise ValueError(f"environment reported labels {sorted(key)}: {e}") from None
            self.cache[key] = idx
        return idx


__all__ = ["LabelReader"]
