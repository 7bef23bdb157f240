"""The intermediate representation of a `.cra` spec: frozen dataclasses, each with its Location.

The IR is what the user wrote, resolved into a tree but not yet checked: names are strings, so
that the checks can report unknown names with the location of the mistake.  Nothing here imports
Lark or numpy.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal, TypeVar

from cra_lang.lang.diagnostics import Diagnostic, Location

# ---------------------------------------------------------------------------- guards


class _Tree:
    """Structural `==` and `hash` for guard and term nodes, computed without recursion.

    The generated dataclass methods recurse once per level and fail on a guard 1,000 deep;
    these walk the two trees with an explicit stack instead.
    """

    __slots__ = ()

    def _fields(self) -> tuple:
        return tuple(getattr(self, f) for f in self.__dataclass_fields__)  # type: ignore[attr-defined]

    def __eq__(self, other: object) -> bool:
        stack = [(self, other)]
        while stack:
            a, b = stack.pop()
            if a is b:
                continue
            if type(a) is not type(b):
                return False
            if not isinstance(a, _Tree):
                if isinstance(a, tuple):
                    if len(a) != len(b):  # type: ignore[arg-type]
                        return False
                    stack.extend(zip(a, b, strict=True))  # type: ignore[call-overload]
                elif a != b:
                    return False
                continue
            stack.extend(zip(a._fields(), b._fields(), strict=True))  # type: ignore[union-attr]
        return True

    def __hash__(self) -> int:
        def own(n: _Tree) -> tuple:
            return tuple(v for v in n._fields() if not _is_sub(v))

        return fold(self, _sub_nodes, lambda n, hs: hash((type(n).__name__, own(n), *hs)))


def _is_sub(v: object) -> bool:
    return isinstance(v, _Tree) or (isinstance(v, tuple) and any(isinstance(x, _Tree) for x in v))


def _sub_nodes(n: _Tree) -> tuple:
    out: list = []
    for v in n._fields():
        if isinstance(v, _Tree):
            out.append(v)
        elif isinstance(v, tuple):
            out.extend(x for x in v if isinstance(x, _Tree))
    return tuple(out)



@dataclass(frozen=True, eq=False)
class GConst(_Tree):
    """`true` or `false`."""

    value: bool
    loc: Location


@dataclass(frozen=True, eq=False)
class GProp(_Tree):
    """A proposition holds in the current label."""

    name: str
    loc: Location


@dataclass(frozen=True, eq=False)
class GZero(_Tree):
    """A zero test: `n == 0` (is_zero=True) or `n != 0` (is_zero=False)."""

    counter: str
    is_zero: bool
    loc: Location


@dataclass(frozen=True, eq=False)
class GNot(_Tree):
    arg: Guard
    loc: Location


@dataclass(frozen=True, eq=False)
class GAnd(_Tree):
    args: tuple[Guard, ...]
    loc: Location


@dataclass(frozen=True, eq=False)
class GOr(_Tree):
    args: tuple[Guard, ...]
    loc: Location


Guard = GConst | GProp | GZero | GNot | GAnd | GOr

# ---------------------------------------------------------------------------- reward terms


@dataclass(frozen=True, eq=False)
class TNum(_Tree):
    value: float
    loc: Location


@dataclass(frozen=True, eq=False)
class TFeature(_Tree):
    """A feature of (s, a, s'); `index` selects one component of a vector feature."""

    name: str
    index: int | None
    loc: Location


@dataclass(frozen=True, eq=False)
class TUnary(_Tree):
    op: Literal["neg"]
    arg: Term
    loc: Location


@dataclass(frozen=True, eq=False)
class TBinary(_Tree):
    op: Literal["+", "-", "*", "/", "^"]
    left: Term
    right: Term
    loc: Location


@dataclass(frozen=True, eq=False)
class TNary(_Tree):
    """A left-associative chain `args[0] ops[0] args[1] ops[1] ...` of one precedence level.

    The parser writes `a + b - c` (and `a * b / c`) this way instead of nested `TBinary`s, so a
    sum of 10,000 terms is one node, not a tree 10,000 deep.  `ops` are all of `+`/`-` or all
    of `*`/`/`; `len(ops) == len(args) - 1`; evaluation goes left to right.
    """

    ops: tuple[Literal["+", "-", "*", "/"], ...]
    args: tuple[Term, ...]
    loc: Location


@dataclass(frozen=True, eq=False)
class TCall(_Tree):
    func: str
    args: tuple[Term, ...]
    loc: Location


Term = TNum | TFeature | TUnary | TBinary | TNary | TCall

Node = Guard | Term


def children(node: Node) -> tuple[Node, ...]:
    """The sub-guards or sub-terms of a node (leaves have none)."""
    if isinstance(node, (GNot, TUnary)):
        return (node.arg,)
    if isinstance(node, (GAnd, GOr, TNary, TCall)):
        return node.args
    if isinstance(node, TBinary):
        return (node.left, node.right)
    return ()


N = TypeVar("N")
R = TypeVar("R")


def fold(root: N, kids: Callable[[N], Sequence[N]], combine: Callable[[N, list[R]], R],
         enter: Callable[[N], None] | None = None) -> R:
    """Bottom-up evaluation of a tree without recursion: `combine(node, results of its kids)`.

    Guards and terms nest as deep as the user writes them (500 `not`s, 400 nested `abs(`), so
    every walker of the IR (and of compiled reward trees) goes through this loop instead of
    Python recursion.  `enter` is called on each node before its kids are visited.
    """
    results: list[R] = []
    stack: list[tuple[N, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        if done:
            n = len(kids(node))
            args = results[len(results) - n:] if n else []
            if n:
                del results[len(results) - n:]
            results.append(combine(node, args))
            continue
        if enter is not None:
            enter(node)
        stack.append((node, True))
        stack.extend((k, False) for k in reversed(kids(node)))
    return results[0]


def walk(root: Node) -> list[Node]:
    """Every node of a guard or term, parents before children, without recursion."""
    out: list[Node] = []
    stack: list[Node] = [root]
    while stack:
        node = stack.pop()
        out.append(node)
        stack.extend(reversed(children(node)))
    return out


def depth(root: Node) -> int:
    """Nesting depth of a guard or term (a leaf has depth 1)."""
    return fold(root, children, lambda _n, ds: 1 + max(ds, default=0))

# ---------------------------------------------------------------------------- declarations

StateKind = Literal["normal", "accept", "reject"]


@dataclass(frozen=True)
class ParamRef:
    """A use of a parameter where an integer is written (`horizon N`, `n = N`, `do n += N`).

    Only the parser makes these; `params.resolve` replaces every one by its integer right after
    parsing, so the checks and everything downstream see ordinary ints.  `negate` is set for
    `do n -= N`.
    """

    name: str
    negate: bool
    loc: Location


@dataclass(frozen=True)
class ParamDecl:
    """`param N = 3 [in 1..10]`; after `params.resolve`, `value` is the value in use (the
    default or a `--param` override) and `overridden` says which."""

    name: str
    value: int
    low: int | None
    high: int | None
    loc: Location
    overridden: bool = False


@dataclass(frozen=True)
class Continuing:
    """`continuing [success >= X]`: a task without a required accepting state (Definition 1
    allows F = {}); an episode succeeds when its undiscounted return reaches `threshold`
    (None: a positive return).  `threshold` is a ParamRef until `params.resolve`."""

    threshold: float | ParamRef | None
    loc: Location


@dataclass(frozen=True)
class PropositionDecl:
    name: str
    loc: Location


@dataclass(frozen=True)
class CounterDecl:
    name: str
    initial: int | ParamRef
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
    amount: int | ParamRef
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


# ---------------------------------------------------------------------------- composition
#
# A spec may import others and define its machine from them (docs/language.md "Composition");
# `cra_lang.lang.compose` turns such a spec into one ordinary `Spec` by product construction.


@dataclass(frozen=True)
class Import:
    """`import "PATH" as ALIAS`; PATH is relative to the importing file."""

    path: str
    alias: str
    loc: Location
    path_loc: Location
    alias_loc: Location


@dataclass(frozen=True)
class CRef:
    """An imported machine named by its alias inside a composition expression."""

    alias: str
    loc: Location


@dataclass(frozen=True)
class COp:
    """`a and b ...`, `a or b ...` or `a then b ...`: one flat chain of one operator."""

    op: Literal["and", "or", "then"]
    args: tuple[ComposeExpr, ...]
    loc: Location


@dataclass(frozen=True)
class LtlfDecl:
    """`ltlf goal "FORMULA" [reward TERM]` or `ltlf constraint "FORMULA" [reward TERM]`: an
    LTLf formula (lang/ltlf.py), as a statement of a spec or as a part of a composition.

    `formula` is the text between the quotes (its positions are offsets from one past
    `formula_loc`'s column).  A goal completes when the formula is satisfied and pays `reward`
    (default 1) on that step; a constraint never completes and pays `reward` (default none)
    on the step it fails.  The parser expands a statement before any check (`Spec.ltlf` holds
    it only when `parse` is asked not to); a composition builds its parts."""

    reading: Literal["goal", "constraint"]
    formula: str
    formula_loc: Location
    reward: Term | None
    loc: Location


ComposeExpr = CRef | COp | LtlfDecl


def compose_children(e: ComposeExpr) -> tuple[ComposeExpr, ...]:
    return e.args if isinstance(e, COp) else ()


@dataclass(frozen=True)
class Composition:
    """`machine NAME = EXPR`: the spec's machine is the product of its imports."""

    name: str
    expr: ComposeExpr
    loc: Location


@dataclass(frozen=True)
class PatternDecl:
    """`pattern BODY [ignore P, Q] [reward TERM]`: a counting pattern (lang/pattern.py).

    `body` is the pattern's own text, parsed by `cra_lang.lang.pattern` (its positions are
    offsets from `body_loc`); the parser expands the statement into states, counters and
    transitions before any check (`Spec.patterns` holds it only when `parse` is asked not to).
    """

    body: str
    body_loc: Location
    ignore: tuple[PropositionDecl, ...]
    reward: Term | None
    loc: Location


@dataclass(frozen=True)
class Spec:
    """A whole spec as written.  Lists keep declaration order: it fixes every index later."""

    file: str
    name: str | None
    horizon: int | ParamRef | None
    start: str | None
    exclusive: bool
    propositions: tuple[PropositionDecl, ...]
    counters: tuple[CounterDecl, ...]
    features: tuple[FeatureDecl, ...]
    states: tuple[StateDecl, ...]
    transitions: tuple[Transition, ...]
    settings: tuple[Setting, ...]
    loc: Location
    continuing: Continuing | None = None
    params: tuple[ParamDecl, ...] = ()
    patterns: tuple[PatternDecl, ...] = ()
    ltlf: tuple[LtlfDecl, ...] = ()
    warnings: tuple[Diagnostic, ...] = ()  # found while expanding a statement; `check` adds them
    imports: tuple[Import, ...] = ()
    composition: Composition | None = None

    def _repr_mimebundle_(self, include=None, exclude=None) -> dict[str, str] | None:
        """Jupyter's rich display: the compiled machine's drawing and a stepper
        (cra_lang.view.notebook); None (the plain repr) for a spec that does not compile."""
        from cra_lang.view.notebook import spec_bundle

        return spec_bundle(self)

    def _repr_html_(self) -> str | None:
        from cra_lang.view.notebook import spec_bundle

        bundle = spec_bundle(self)
        return None if bundle is None else bundle.get("text/html")

    def setting(self, key: str) -> Setting | None:
        for s in self.settings:
            if s.key == key:
                return s
        return None
