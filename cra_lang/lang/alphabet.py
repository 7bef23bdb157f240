"""The input alphabet Σ of a machine: which sets of propositions can be read, and their indices.

With `exclusive` propositions (at most one true per step, as in LetterWorld and OfficeWorld) the
alphabet is {∅, {p_1}, ..., {p_n}}, so tables have n+1 columns instead of 2^n.  Otherwise a label
index is the bitmask of true propositions, bit i for the i-th declared proposition.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from cra_lang.lang.lazy import lazy_import

np = lazy_import("numpy", globals())  # `cra check` needs no numpy (lang/lazy.py)

if TYPE_CHECKING:
    import numpy as np

MAX_FULL_PROPOSITIONS = 16


@dataclass(frozen=True)
class Alphabet:
    propositions: tuple[str, ...]
    exclusive: bool
    _index: dict[str, int] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_index", {p: i for i, p in enumerate(self.propositions)})

    @property
    def size(self) -> int:
        n = len(self.propositions)
        return n + 1 if self.exclusive else 1 << n

    def bits(self) -> np.ndarray:
        """Boolean matrix [label, proposition]: which propositions hold in each label."""
        n = len(self.propositions)
        if self.exclusive:
            out = np.zeros((n + 1, n), dtype=bool)
            out[np.arange(1, n + 1), np.arange(n)] = True
            return out
        labels = np.arange(1 << n, dtype=np.int64)[:, None]
        return ((labels >> np.arange(n, dtype=np.int64)[None, :]) & 1).astype(bool)

    def index(self, props: Iterable[str]) -> int:
        """Index of the label in which exactly `props` hold; ValueError if it is not in Σ."""
        ids = []
        for p in props:
            try:
                ids.append(self._index[p])
            except KeyError:
                raise ValueError(f"unknown proposition {p!r}; known: "
                                 f"{', '.join(self.propositions) or '(none)'}") from None
        ids = sorted(set(ids))
        if self.exclusive:
            if len(ids) > 1:
                names = ", ".join(self.propositions[i] for i in ids)
                raise ValueError(f"propositions are exclusive, but {names} hold together")
            return ids[0] + 1 if ids else 0
        mask = 0
        for i in ids:
            mask |= 1 << i
        return mask

    def mask_to_index(self) -> np.ndarray | None:
        """For exclusive alphabets: array bitmask -> label index (-1 if invalid); None otherwise.

        Environments may report labels as bitmasks over the same proposition order.
        """
        n = len(self.propositions)
        if not self.exclusive or n > MAX_FULL_PROPOSITIONS:
            return None
        out = np.full(1 << n, -1, dtype=np.int64)
        out[0] = 0
        out[1 << np.arange(n)] = np.arange(1, n + 1)
        return out

    def label(self, index: int) -> frozenset[str]:
        if not 0 <= index < self.size:
            raise ValueError(f"label index {index} out of range 0..{self.size - 1}")
        if self.exclusive:
            return frozenset() if index == 0 else frozenset({self.propositions[index - 1]})
        return frozenset(p for i, p in enumerate(self.propositions) if index >> i & 1)

    def format(self, index: int) -> str:
        """The trace-token form used by `cra simulate`: '-' or props joined by '+'."""
        props = self.label(index)
        if not props:
            return "-"
        return "+".join(p for p in self.propositions if p in props)

    def parse_token(self, token: str) -> int:
        """Inverse of `format`: '-' is the empty label, 'A+B' is {A, B}."""
        if token == "-":
            return self.index(())
        parts = token.split("+")
        if any(not p for p in parts):
            raise ValueError(f"malformed label token {token!r}")
        return self.index(parts)
