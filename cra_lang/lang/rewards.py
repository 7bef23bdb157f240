"""Executable reward functions: constants (CCRA, Definition 2) and numpy terms over features.

A term is a small tree of numpy operations built by `cra_lang.lang.terms` from the IR; nothing is
evaluated from text.  Features are passed as a mapping name -> array; a leading batch axis is
allowed (vector features keep their components on the last axis), so one call can score many
ground transitions at once.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

from cra_lang.lang.ir import fold
from cra_lang.lang.lazy import lazy_import

np = lazy_import("numpy", globals())  # `cra check` needs no numpy (lang/lazy.py)

if TYPE_CHECKING:
    import numpy as np

    Features = Mapping[str, np.ndarray]
    OPS: dict[str, Callable[..., np.ndarray]]


class Node:
    """A compiled term node; `vector` is True when it yields a vector (last axis)."""

    vector: bool = False

    def __call__(self, f: Features) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    def features(self) -> set[str]:
        return set()


@dataclass(frozen=True)
class Const(Node):
    value: float

    def __call__(self, f: Features) -> np.ndarray:
        return np.float64(self.value)


@dataclass(frozen=True)
class Feat(Node):
    name: str
    index: int | None
    vector: bool

    def __call__(self, f: Features) -> np.ndarray:
        try:
            v = np.asarray(f[self.name], dtype=np.float64)
        except KeyError:
            raise KeyError(f"reward term needs feature {self.name!r}, which the environment "
                           f"did not provide (got: {', '.join(sorted(f)) or 'none'})") from None
        return v[..., self.index] if self.index is not None else v

    def features(self) -> set[str]:
        return {self.name}


@dataclass(frozen=True)
class Op(Node):
    """Element-wise numpy operation on already-compiled children."""

    name: str
    fn: Callable[..., np.ndarray]
    args: tuple[Node, ...]
    vector: bool

    def __call__(self, f: Features) -> np.ndarray:
        # bottom-up without recursion: a term may nest hundreds of calls deep (`abs(abs(...))`)
        return fold(self, _kids, lambda n, vals: n.fn(*vals) if isinstance(n, Op) else n(f))

    def features(self) -> set[str]:
        out: set[str] = set()
        stack: list[Node] = [self]
        while stack:
            n = stack.pop()
            if isinstance(n, Feat):
                out.add(n.name)
            stack.extend(_kids(n))
        return out


def _kids(n: Node) -> tuple[Node, ...]:
    return n.args if isinstance(n, Op) else ()


def _norm(v: np.ndarray) -> np.ndarray:
    return np.sqrt(np.sum(v * v, axis=-1))


def _dist(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    d = u - v
    return np.sqrt(np.sum(d * d, axis=-1))


def _lazy_globals() -> dict[str, object]:
    """`Features` and `OPS` (numpy objects), made on first use: see `__getattr__`."""
    return {"Features": Mapping[str, np.ndarray], "OPS": {
        "neg": np.negative,
        "+": np.add,
        "-": np.subtract,
        "*": np.multiply,
        "/": np.divide,
        "^": np.power,
        "abs": np.abs,
        "sqrt": np.sqrt,
        "min": np.minimum,
        "max": np.maximum,
        "norm": _norm,
        "dist": _dist,
    }}


def __getattr__(name: str) -> object:
    """Module attributes built from numpy on first use (PEP 562), then cached as globals."""
    if name in ("Features", "OPS"):
        globals().update(_lazy_globals())
        return globals()[name]
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


@dataclass(frozen=True)
class Reward:
    """One reward function of the machine, with bounds over the declared feature ranges.

    `low` is what Definition 5's graph needs (the minimum of a transition's reward function).
    """

    term: Node
    low: float
    high: float
    text: str

    @property
    def is_constant(self) -> bool:
        return isinstance(self.term, Const)

    @property
    def constant(self) -> float:
        if not isinstance(self.term, Const):
            raise ValueError(f"reward '{self.text}' is a term over features, not a constant")
        return self.term.value

    def __call__(self, features: Features | None = None) -> np.ndarray:
        if isinstance(self.term, Const):
            return np.float64(self.term.value)
        if features is None:
            raise ValueError(f"reward '{self.text}' needs environment features "
                             f"({', '.join(sorted(self.term.features()))})")
        return self.term(features)


ZERO = Reward(Const(0.0), 0.0, 0.0, "0")
