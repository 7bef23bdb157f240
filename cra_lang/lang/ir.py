"""The intermediate representation of a `.cra` spec: frozen dataclasses, each with its Location.

The IR is what the user wrote, resolved into a tree but not yet checked: names are strings, so
that the checks can report unknown names with the location of the mistake.  Nothing here imports
Lark or numpy.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from cra_lang.lang.diagnostics import Location

# ---------------------------------------------------------------------------- guards


@dataclass(frozen=True)
class GConst:
    """`true` or `false`."""

    value: bool
    loc: Location


@dataclass(frozen=True)
class GProp:
    """A proposition holds in the current label."""

    name: str
    loc: Location


@dataclass(frozen=True)
class GZero:
    """A zero test: `n == 0` (is_zero=True) or `n != 0` (is_zero=False)."""

    counter: str
    is_zero: bool
    loc: Location


@dataclass(frozen=True)
class GNot:
    arg: Guard
    loc: Location


@dataclass(frozen=True)
class GAnd:
    args: tuple[Guard, ...]
    loc: Location


@dataclass(frozen=True)
class GOr:
    args: tuple[Guard, ...]
    loc: Location


Guard = GConst | GProp | GZero | GNot | GAnd | GOr

# ---------------------------------------------------------------------------- reward terms


@dataclass(frozen=True)
class TNum:
    value: float
    loc: Location


@dataclass(frozen=True)
class TFeature:
    """A feature of (s, a, s'); `index` selects one component of a vector feature."""

    name: str
    index: int | None
    loc: Location


@dataclass(frozen=True)
class TUnary:
    op: Literal["neg"]
    arg: Term
    loc: Location


@dataclass(frozen=True)
class TBinary:
    op: Literal["+", "-", "*", "/", "^"]
    left: Term
    right: Term
    loc: Location


@dataclass(frozen=True)
class TCall:
    func: str
    args: tuple[Term, ...]
    loc: Location


Term = TNum | TFeature | TUnary | TBinary | TCall

# ---------------------------------------------------------------------------- declarations

StateKind = Literal["normal", "accept", "reject"]


@dataclass(frozen=True)
class PropositionDecl:
    name: str
    loc: Location


@dataclass(frozen=True)
class CounterDecl:
    name: str
    initial: int
    loc: Location


@dataclass(frozen=True)
class FeatureDecl:
    """A named feature the environment exports; `dim` None means a scalar."""

    name: str
    dim: int | None
    low: float
    high: float
    loc: Location


@dataclass(frozen=True)
class StateDecl:
    name: str
    kind: StateKind
    loc: Location


@dataclass(frozen=True)
class Update:
    """`counter += amount` (amount may be negative for `-=`)."""

    counter: str
    amount: int
    loc: Location


@dataclass(frozen=True)
class Transition:
    """A rule `source -> target on guard do updates reward term`; guard None means `otherwise`."""

    source: str
    target: str
    guard: Guard | None
    updates: tuple[Update, ...]
    reward: Term | None
    loc: Location
    source_loc: Location
    target_loc: Location

    @property
    def is_default(self) -> bool:
        return self.guard is None


@dataclass(frozen=True)
class Setting:
    """A one-off declaration (`machine`, `horizon`, `start`), kept to report duplicates."""

    key: str
    value: str
    loc: Location


@dataclass(frozen=True)
class Spec:
    """A whole spec as written.  Lists keep declaration order: it fixes every index later."""

    file: str
    name: str | None
    horizon: int | None
    start: str | None
    exclusive: bool
    propositions: tuple[PropositionDecl, ...]
    counters: tuple[CounterDecl, ...]
    features: tuple[FeatureDecl, ...]
    states: tuple[StateDecl, ...]
    transitions: tuple[Transition, ...]
    settings: tuple[Setting, ...]
    loc: Location

    def setting(self, key: str) -> Setting | None:
        for s in self.settings:
            if s.key == key:
                return s
        return None
