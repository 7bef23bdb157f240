"""reward_machines RM text -> `.cra` spec, without eval: the library behind `cra import-rm`.

The reward_machines project (Toro Icarte et al., JAIR 2022) stores a reward machine (RM) as a
text file that its loader reads with Python's `eval`, line by line.  We parse the same text with a
Lark grammar (`grammars/rm.lark`) instead, so a file can never run code, and every mistake is
reported as `FILE:LINE:COL: error: MESSAGE` with the source line and a caret.

Format (one item per line, `#` starts a comment, blank lines are skipped):

    0                                              # line 1: the initial state
    [2]                                            # line 2: the terminal states
    (0, 1, 'f&!n', ConstantRewardFunction(0))      # (u1, u2, FORMULA, REWARD) per line

FORMULA is a DNF over one-character propositions: `|` separates disjuncts, `&` conjuncts, `!`
negates, `True`/`False` are constants, there are no parentheses, and whitespace is rejected
(reward_machines does not strip it, so `'f & g'` would never hold there).

Meaning, which the generated spec reproduces exactly (Theorem 4 of Bester 2024: an RM is a CRA
without counters):

* From state u the transitions of u are tried in file order; the first whose formula holds
  fires.  The importer turns this first-match order into guards that exclude each other, as the
  determinism check of `cra check` requires: a later guard g_i becomes
  `g_i and not (g_1 or ... or g_{i-1})`, where only the disjuncts of earlier formulas that
  overlap g_i are kept (the others are false wherever g_i holds, so dropping them changes
  nothing; overlap is decided over the spec's label alphabet, which is why `exclusive`
  propositions usually need no exclusions at all).  A transition that can never fire
  (earlier formulas cover it, or its formula is unsatisfiable) becomes a comment.
* If no formula holds, the RM "falls off": the episode ends with reward 0.  This becomes an
  explicit `uN -> fail otherwise` transition into a rejecting terminal `fail` (only for states
  where some label is left unmatched).
* Lines leaving a terminal state are ignored, as reward_machines ignores them.
* A second line for the same (u1, u2) pair is an error: the (u1, u2)-keyed loader of
  reward_machines (`delta_u[u1][u2] = dnf_formula`) lets the later line silently overwrite the
  earlier one.  So is a second line with the same (u1, FORMULA): the formula-keyed loader of
  later versions (`delta_u[u1][dnf_formula] = u2`) overwrites those instead.
* Only `ConstantRewardFunction(r)` is supported; other reward classes are reported with their
  line, since their rewards depend on the environment state and have no `.cra` counterpart here.

Accepting vs rejecting terminals: the RM format has only "terminal".  We call an RM terminal
*accepting* iff some transition into it that can fire pays a positive reward: reaching it is the
task's success (OfficeWorld: delivering coffee pays 1).  Every other RM terminal, i.e. one only
entered with reward <= 0 (a penalty or neutral sink), is *rejecting*, and so is the fall-off
terminal `fail`.  Terminals listed on line 2 but never entered (no transition that can fire
leads there) are left out of the spec with a comment, as `cra check` would call them unreachable.

The spec is built as IR (`lang.ir`) and printed by `lang.printer` in its `SECTIONS` layout,
with the comments above.  It is returned only if `cra check` accepts it (`verify`): an RM of a
*continuing task* (no terminal entered with a positive reward, or none reachable from the
initial state, or no terminal at all) has no accepting state: it is written as a `continuing`
spec (Definition 1 lets F be empty; Theorem 4: every RM is a CRA), whose episodes succeed by
return (a positive return, the same meaning of success as "entered with a positive reward"),
and the caller is told why (`notices`, printed on stderr by `cra import-rm`).

The published-code quirk (`published_fall_off_reward=True`, `--published-fall-off-reward`): the
(u1, u2)-keyed version of reward_machines' `reward_machine.py` maps every terminal to the single
id `self.terminal_u = -1` when loading (`if u2 in terminal_states: u2 = self.terminal_u`, then
`self.delta_r[u1][u2] = reward_function`); on a fall-off `_compute_next_state` returns
`self.terminal_u`, and `_get_reward` pays `self.delta_r[u1][u2]` whenever that key exists.  So a
fall-off from a state with an explicit transition into a terminal pays *that* transition's
reward (OfficeWorld coffee task: stepping on a decoration while carrying coffee ends the episode
with reward 1).  With the flag the `otherwise` transition of such a state carries that reward; a
state with transitions into two different terminals is then an error, because the published code
merges them into one entry (the later line overwrites the earlier), which no faithful spec can
reproduce.  (The formula-keyed version pays 0 on a fall-off, `phi == "no formula"`, i.e. the
documented meaning, which is our default.)
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedInput

from cra_lang.lang import ir, lark_errors, printer
from cra_lang.lang.diagnostics import CraError, Diagnostic, Location, did_you_mean

FALL_OFF_STATE = "fail"
"""Name of the rejecting terminal that stands for "no formula holds"."""

# Reserved words of grammars/cra.lark: a machine name must avoid them.
CRA_KEYWORDS = frozenset({
    "machine", "horizon", "propositions", "counters", "features", "states", "start", "accept",
    "reject", "on", "otherwise", "do", "reward", "exclusive", "in", "and", "or", "not", "true",
    "false", "continuing", "param", "success", "pattern", "ignore", "import", "as",
    "then", "ltlf", "goal", "constraint",
})

_MAX_ENUMERATED_PROPS = 16  # beyond this, overlap is decided syntactically (still exact)

_HUMAN = {
    "INT": "a non-negative integer",
    "SIGNED_NUMBER": "a number",
    "STRING": "a quoted formula",
    "NAME": "a name",
    "PROP": "a one-character proposition",
    "_NL": "a new line",
    "$END": "end of file",
}


# ---------------------------------------------------------------------------- data


@dataclass(frozen=True)
class Literal:
    """A proposition or its negation; `prop is None` is the constant `positive` (True/False)."""

    prop: str | None
    positive: bool

    def holds(self, label: frozenset[str]) -> bool:
        if self.prop is None:
            return self.positive
        return (self.prop in label) == self.positive


Conj = tuple[Literal, ...]
Dnf = tuple[Conj, ...]


def eval_dnf(dnf: Dnf, label: frozenset[str]) -> bool:
    """Whether a parsed formula holds when exactly the propositions in `label` are true."""
    return any(all(lit.holds(label) for lit in conj) for conj in dnf)


@dataclass(frozen=True)
class RmTransition:
    """One `(u1, u2, 'FORMULA', RewardFunction(...))` line."""

    source: int
    target: int
    formula: Dnf
    formula_text: str
    reward: float
    line: int
    loc: Location


@dataclass(frozen=True)
class RewardMachineFile:
    """A parsed RM file, before any import decision."""

    file: str
    initial: int
    initial_loc: Location
    terminals: tuple[int, ...]
    terminals_loc: Location  # line 2, the list of terminal states
    transitions: tuple[RmTransition, ...]  # out of non-terminal states, in file order
    ignored: tuple[RmTransition, ...]  # out of terminal states (reward_machines skips them)

    def propositions(self) -> list[str]:
        """Propositions mentioned by the used formulas, sorted."""
        return sorted({lit.prop for t in self.transitions for c in t.formula for lit in c
                       if lit.prop is not None})


# ---------------------------------------------------------------------------- parsing


@functools.lru_cache(maxsize=1)
def rm_parser() -> Lark:
    """The Lark parser of `grammars/rm.lark` (package data), with `start` and `dnf` entry points."""
    text = resources.files("cra_lang.grammars").joinpath("rm.lark").read_text(encoding="utf-8")
    return Lark(text, parser="lalr", strict=True, propagate_positions=True,
                maybe_placeholders=False, start=["start", "dnf"])


def _syntax_error(err: UnexpectedInput, file: str,
                  embedding: lark_errors.Embedding = lark_errors.IN_FILE) -> Diagnostic:
    """A Lark error in an RM file (or in a formula embedded in it) as a diagnostic."""
    return lark_errors.syntax_diagnostic(err, file, rm_parser(), _HUMAN, "rm-syntax", embedding)


def _tok_loc(file: str, tok: Token) -> Location:
    return Location(file, tok.line or 1, tok.column or 1, tok.end_line, tok.end_column)


def _meta_loc(file: str, tree: Tree) -> Location:
    m = tree.meta
    return Location(file, m.line, m.column, m.end_line, m.end_column)


def _parse_formula(tok: Token, file: str, diags: list[Diagnostic]) -> Dnf | None:
    """Parse the inside of a quoted formula token, reporting errors at their file position."""
    body = str(tok)[1:-1]
    base = (tok.column or 1) + 1  # file column of the formula's first character
    ws = re.search(r"\s", body)
    if ws:
        col = base + ws.start()
        diags.append(Diagnostic(
            "error", "whitespace inside a formula: reward_machines does not strip it, so a "
            "proposition with a space next to it never holds there; remove the space",
            Location(file, tok.line or 1, col, tok.line, col + 1), code="rm-syntax"))
        return None
    try:
        tree = rm_parser().parse(body, start="dnf")
    except UnexpectedInput as err:
        inside = lark_errors.Embedding((tok.line or 1) - 1, base - 1, "end of formula")
        diags.append(_syntax_error(err, file, inside))
        return None

    def lit(node: Tree) -> Literal:
        if node.data == "neg":
            inner = lit(node.children[0])
            return Literal(inner.prop, not inner.positive)
        if node.data in ("true", "false"):
            return Literal(None, node.data == "true")
        prop = node.children[0]
        if not re.fullmatch(r"[A-Za-z_]", str(prop)):
            col = base + (prop.column or 1) - 1
            diags.append(Diagnostic(
                "error", f"proposition '{prop}' is not a valid .cra name (a letter or '_')",
                Location(file, tok.line or 1, col, tok.line, col + 1), code="rm-proposition"))
        return Literal(str(prop), True)

    return tuple(tuple(lit(c) for c in conj.children) for conj in tree.children)


def _reward(tree: Tree, file: str, diags: list[Diagnostic]) -> float | None:
    """The value of `ConstantRewardFunction(r)`; any other class or a non-finite r is an error."""
    cls = tree.children[0]
    args = tree.children[1:]
    if str(cls) != "ConstantRewardFunction":
        diags.append(Diagnostic(
            "error", f"unsupported reward function '{cls}' on line {cls.line}: only "
            "ConstantRewardFunction(r) can be imported (other classes depend on the "
            "environment state)", _tok_loc(file, cls), code="rm-unsupported"))
        return None
    if len(args) != 1 or not isinstance(args[0], Tree) or args[0].data != "number":
        where = _meta_loc(file, tree)
        diags.append(Diagnostic("error", "ConstantRewardFunction takes exactly one number",
                                where, code="rm-reward"))
        return None
    value = float(str(args[0].children[0]))  # float() of a digit string never overflows
    if not math.isfinite(value):
        diags.append(Diagnostic(
            "error", f"reward {args[0].children[0]} is too large: it is not a finite "
            "floating-point number, and a .cra reward must be finite",
            _meta_loc(file, args[0]), code="rm-reward"))
        return None
    return value


def _transition(node: Tree, file: str, diags: list[Diagnostic]) -> RmTransition | None:
    """One `(u1, u2, 'FORMULA', REWARD)` line, or None (errors appended to `diags`)."""
    src_tok, dst_tok, formula_tok, reward_node = node.children
    formula = _parse_formula(formula_tok, file, diags)
    reward = _reward(reward_node, file, diags)
    if formula is None or reward is None:
        return None
    return RmTransition(int(src_tok), int(dst_tok), formula, str(formula_tok)[1:-1], reward,
                        node.meta.line, _meta_loc(file, node))


def _duplicate(t: RmTransition, by_pair: dict[tuple[int, int], RmTransition],
               by_formula: dict[tuple[int, str], RmTransition]) -> Diagnostic | None:
    """An error if `t` repeats a (u1, u2) pair or a (u1, FORMULA) of an earlier line."""
    prev = by_pair.get((t.source, t.target))
    if prev is not None:
        return Diagnostic(
            "error", f"duplicate transition ({t.source}, {t.target}): line {t.line} would "
            f"silently overwrite line {prev.line} in reward_machines; merge the two "
            "formulas with '|' instead", t.loc,
            ((f"the first line for ({t.source}, {t.target})", prev.loc),), code="rm-duplicate")
    prev = by_formula.get((t.source, t.formula_text))
    if prev is not None:
        return Diagnostic(
            "error", f"duplicate formula '{t.formula_text}' out of state {t.source}: line "
            f"{t.line} would silently overwrite line {prev.line} in the formula-keyed "
            "reward_machines loader; remove one of them", t.loc,
            ((f"the first line with this formula out of {t.source}", prev.loc),),
            code="rm-duplicate")
    return None


def _transitions(tree: Tree, file: str, terminals: Sequence[int], diags: list[Diagnostic]
                 ) -> tuple[list[RmTransition], list[RmTransition]]:
    """(used, ignored): the transition lines out of non-terminal and out of terminal states."""
    used: list[RmTransition] = []
    ignored: list[RmTransition] = []
    by_pair: dict[tuple[int, int], RmTransition] = {}
    by_formula: dict[tuple[int, str], RmTransition] = {}
    for node in tree.children:
        t = _transition(node, file, diags) if node.data == "transition" else None
        if t is None:
            continue
        if t.source in terminals:
            ignored.append(t)
            continue
        dup = _duplicate(t, by_pair, by_formula)
        if dup is not None:
            diags.append(dup)
            continue
        by_pair[(t.source, t.target)] = t
        by_formula[(t.source, t.formula_text)] = t
        used.append(t)
    return used, ignored


def parse_rm(text: str, filename: str) -> RewardMachineFile:
    """Parse an RM file; raise `CraError` with every problem found (duplicates included)."""
    sources = {filename: text}
    try:
        tree = rm_parser().parse(text, start="start")
    except UnexpectedInput as err:
        raise CraError([_syntax_error(err, filename)], sources) from None
    diags: list[Diagnostic] = []
    initial_tok = next(c for c in tree.children if c.data == "initial").children[0]
    terminals_node = next(c for c in tree.children if c.data == "terminals")
    terminals = tuple(dict.fromkeys(int(t) for t in terminals_node.children))
    initial, initial_loc = int(initial_tok), _tok_loc(filename, initial_tok)
    terminals_loc = _meta_loc(filename, terminals_node)
    if initial in terminals:
        diags.append(Diagnostic("error", f"the initial state {initial} is terminal", initial_loc,
                                ((f"terminal states: {list(terminals)}", terminals_loc),),
                                code="rm-initial"))
    used, ignored = _transitions(tree, filename, terminals, diags)
    if diags:
        raise CraError(diags, sources)
    return RewardMachineFile(filename, initial, initial_loc, terminals, terminals_loc,
                             tuple(used), tuple(ignored))


def read_rm_file(path: str | Path) -> str:
    """The text of an RM file; not UTF-8 is a located `CraError`, OSError passes through."""
    data = Path(path).read_bytes()
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        line = data.count(b"\n", 0, err.start) + 1
        col = err.start - (data.rfind(b"\n", 0, err.start) + 1) + 1
        raise CraError([Diagnostic(
            "error", f"not UTF-8 text: byte 0x{data[err.start]:02x} cannot be decoded "
            "(save the file as UTF-8)", Location(str(path), line, col, line, col + 1),
            code="rm-encoding")]) from None


# ---------------------------------------------------------------------------- guard algebra


def _conj_satisfiable(lits: Sequence[Literal], exclusive: bool) -> bool:
    """Exact satisfiability of a conjunction of literals (at most one true prop if exclusive)."""
    pos, neg = set(), set()
    for lit in lits:
        if lit.prop is None:
            if not lit.positive:
                return False
        elif lit.positive:
            pos.add(lit.prop)
        else:
            neg.add(lit.prop)
    if pos & neg:
        return False
    return not (exclusive and len(pos) > 1)


def _overlap(a: Dnf, b: Dnf, exclusive: bool) -> bool:
    return any(_conj_satisfiable(c + d, exclusive) for c in a for d in b)


def _labels(props: Sequence[str], exclusive: bool) -> list[frozenset[str]] | None:
    """Every label that can tell the given propositions apart, or None if too many."""
    if exclusive:
        return [frozenset()] + [frozenset({p}) for p in props]
    if len(props) > _MAX_ENUMERATED_PROPS:
        return None
    return [frozenset(c) for r in range(len(props) + 1) for c in itertools.combinations(props, r)]


def _simplify(dnf: Dnf) -> Dnf:
    """Drop `True` conjuncts and `False` disjuncts; keeps meaning, makes the output cleaner."""
    out: list[Conj] = []
    for conj in dnf:
        if any(lit.prop is None and not lit.positive for lit in conj):
            continue
        kept = tuple(lit for lit in conj if lit.prop is not None)
        if not kept:
            return ((),)  # a disjunct that is always true
        out.append(kept)
    return tuple(out)


# ---------------------------------------------------------------------------- guards as IR

_NOWHERE = Location("<import-rm>", 1, 1)  # generated nodes: printed, never reported


def _literal_ir(prop: str, positive: bool) -> ir.Guard:
    atom = ir.GProp(prop, _NOWHERE)
    return atom if positive else ir.GNot(atom, _NOWHERE)


def _conj_ir(conj: Conj) -> ir.Guard:
    lits = [_literal_ir(lit.prop, lit.positive) for lit in conj]  # type: ignore[arg-type]
    return lits[0] if len(lits) == 1 else ir.GAnd(tuple(lits), _NOWHERE)


def _dnf_ir(dnf: Dnf) -> ir.Guard:
    """A DNF as a guard: `false`, `true`, one conjunction, or a disjunction of them."""
    dnf = _simplify(dnf)
    if not dnf or any(not c for c in dnf):
        return ir.GConst(bool(dnf), _NOWHERE)
    if len(dnf) == 1:
        return _conj_ir(dnf[0])
    return ir.GOr(tuple(_conj_ir(c) for c in dnf), _NOWHERE)


def _guard_ir(own: Dnf, excluded: Sequence[Conj]) -> ir.Guard:
    """`own and not (e1 or e2 ...)` as flat as precedence allows (`not a and not b` if simple)."""
    base = _dnf_ir(own)
    excluded = [c for c in dict.fromkeys(_simplify(tuple(excluded))) if c]
    if not excluded:
        return base
    if all(len(c) == 1 for c in excluded):
        neg = [_literal_ir(c[0].prop, not c[0].positive) for c in excluded]  # type: ignore[arg-type]
    else:
        neg = [ir.GNot(_dnf_ir(tuple(excluded)), _NOWHERE)]
    if base == ir.GConst(True, _NOWHERE):
        parts: list[ir.Guard] = []
    else:
        parts = list(base.args) if isinstance(base, ir.GAnd) else [base]
    parts += neg
    return parts[0] if len(parts) == 1 else ir.GAnd(tuple(parts), _NOWHERE)


# ---------------------------------------------------------------------------- import plan


@dataclass(frozen=True)
class _Rules:
    """The planned transition part: printed lines, the transitions that can fire, fall-offs."""

    lines: list[printer.Line]
    fired: list[RmTransition]
    needs_fail: bool


def _state(u: int) -> str:
    return f"u{u}"


def _rule(source: int, target: str, guard: ir.Guard | None, reward: float) -> ir.Transition:
    return ir.Transition(_state(source), target, guard, (),
                         None if reward == 0 else ir.TNum(reward, _NOWHERE),
                         _NOWHERE, _NOWHERE, _NOWHERE)


def _never_fires(t: RmTransition, why: str) -> printer.Line:
    return printer.Line(None, f"line {t.line}: ({t.source}, {t.target}, '{t.formula_text}') "
                              f"never fires: {why}")


def _first_match(ts: Sequence[RmTransition], exclusive: bool
                 ) -> tuple[list[tuple[RmTransition, list[Conj]] | printer.Line], bool]:
    """The transitions of one state with the earlier formulas each must exclude.

    Returns one item per transition, in file order: (transition, excluded conjunctions) for one
    that can fire, a comment line for one that never fires; and whether some label matches none
    (the state can fall off).  Overlap is decided on the labels when they are few enough to
    enumerate, else syntactically (exact for DNFs, but the fall-off is then always kept).
    """
    mentioned = sorted({lit.prop for t in ts for c in t.formula for lit in c
                        if lit.prop is not None})
    labels = _labels(mentioned, exclusive)
    covered: set[frozenset[str]] = set()
    live: list[RmTransition] = []
    out: list[tuple[RmTransition, list[Conj]] | printer.Line] = []
    for t in ts:
        earlier = [c for e in live for c in e.formula]
        if labels is not None:
            holds = {lab for lab in labels if eval_dnf(t.formula, lab)}
            if not holds - covered:
                out.append(_never_fires(t, "its formula is unsatisfiable" if not holds else
                                        "earlier formulas of this state already match all "
                                        "its inputs"))
                continue
            excluded = [c for c in earlier if any(eval_dnf((c,), lab) for lab in holds)]
            covered |= holds
        else:
            excluded = [c for c in earlier if _overlap((c,), t.formula, exclusive)]
            if not _overlap(t.formula, ((),), exclusive):
                out.append(_never_fires(t, "its formula is unsatisfiable"))
                continue
            if any(not c for c in _simplify(tuple(excluded))):
                out.append(_never_fires(t, "an earlier formula of this state always holds"))
                continue
        live.append(t)
        out.append((t, excluded))
    return out, labels is None or bool(set(labels) - covered)


def _fall_off_rewards(rm: RewardMachineFile) -> dict[int, RmTransition]:
    """--published-fall-off-reward: per state, the transition whose reward a fall-off pays."""
    errors, out = [], {}
    for u in dict.fromkeys(t.source for t in rm.transitions):
        into = [t for t in rm.transitions if t.source == u and t.target in rm.terminals]
        if len(into) > 1:
            errors.append(Diagnostic(
                "error", f"--published-fall-off-reward: state {u} has transitions into "
                f"terminals {into[0].target} and {into[1].target}, which the published code "
                f"merges into one (line {into[1].line} overwrites line {into[0].line}); "
                "this cannot be reproduced faithfully", into[1].loc,
                (("the other transition", into[0].loc),), code="rm-published"))
        elif into:
            out[u] = into[0]
    if errors:
        raise CraError(errors)
    return out


def _fall_off_line(u: int, via: RmTransition | None) -> printer.Line:
    note = "no formula holds: falls off the RM"
    if via is not None and via.reward != 0:
        note += f" (published-code reward of line {via.line})"
    return printer.Line(_rule(u, FALL_OFF_STATE, None, 0 if via is None else via.reward), note)


def _plan_rules(rm: RewardMachineFile, states: Sequence[int], exclusive: bool,
                fall_off: dict[int, RmTransition]) -> _Rules:
    """First-match order turned into exclusive guards, state by state, plus the fall-offs."""
    lines: list[printer.Line] = []
    fired: list[RmTransition] = []
    needs_fail = False
    for u in states:
        items, falls = _first_match([t for t in rm.transitions if t.source == u], exclusive)
        for item in items:
            if isinstance(item, printer.Line):
                lines.append(item)
                continue
            t, excluded = item
            fired.append(t)
            lines.append(printer.Line(_rule(u, _state(t.target), _guard_ir(t.formula, excluded),
                                            t.reward), f"line {t.line}"))
        if falls:
            needs_fail = True
            lines.append(_fall_off_line(u, fall_off.get(u)))
    return _Rules(lines, fired, needs_fail)


# ---------------------------------------------------------------------------- the spec


def _header(filename: str, published_fall_off_reward: bool) -> str:
    fall_off = ("0" if not published_fall_off_reward
                else "0, or with the published code's reward (--published-fall-off-reward)")
    return "\n".join([
        f"Imported from {filename}",
        "(reward_machines RM format, Toro Icarte et al., JAIR 2022) by `cra import-rm`;",
        "edit the source and re-import rather than editing this file.",
        "RM state N is uN.  The RM's first-match order is made explicit: later guards",
        "exclude the earlier ones that overlap them.  When no formula holds, the episode",
        f"ends in '{FALL_OFF_STATE}' with reward {fall_off}.",
        "Accepting: terminals entered with a positive reward; all other terminals reject.",
    ])


def _remarks(rm: RewardMachineFile, entered: set[int]) -> list[str]:
    """Comments for the parts of the file the spec leaves out."""
    out = []
    unused = [u for u in rm.terminals if u not in entered]
    if unused:
        out.append(f"terminal state(s) {', '.join(map(str, unused))} of line 2: never entered, "
                   "left out")
    out += [f"line {t.line}: ({t.source}, {t.target}, '{t.formula_text}') leaves a terminal "
            "state: ignored" for t in rm.ignored]
    return out


def _state_decls(normal: Sequence[int], rules: _Rules, terminals: set[int]
                 ) -> tuple[ir.StateDecl, ...]:
    """Normal states, then accepting (entered with a positive reward), then rejecting ones."""
    entered = {t.target for t in rules.fired if t.target in terminals}
    accept = sorted(u for u in entered if any(t.reward > 0 for t in rules.fired
                                              if t.target == u))
    reject = [_state(u) for u in sorted(entered - set(accept))]
    reject += [FALL_OFF_STATE] if rules.needs_fail else []
    return (*(ir.StateDecl(_state(u), "normal", _NOWHERE) for u in normal),
            *(ir.StateDecl(_state(u), "accept", _NOWHERE) for u in accept),
            *(ir.StateDecl(name, "reject", _NOWHERE) for name in reject))


def _spec_ir(rm: RewardMachineFile, props: Sequence[str], exclusive: bool, name: str,
             horizon: int | None, normal: Sequence[int], rules: _Rules) -> ir.Spec:
    return ir.Spec(
        file="<import-rm>", name=name, horizon=horizon, start=_state(rm.initial),
        exclusive=exclusive, propositions=tuple(ir.PropositionDecl(p, _NOWHERE) for p in props),
        counters=(), features=(), states=_state_decls(normal, rules, set(rm.terminals)),
        transitions=tuple(ln.transition for ln in rules.lines if ln.transition is not None),
        settings=(), loc=_NOWHERE)


# ---------------------------------------------------------------------------- checks


def name_problem(name: str) -> str | None:
    """Why `name` cannot be a machine name, or None if it can."""
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name):
        return "a name is a letter or '_' followed by letters, digits or '_'"
    if name in CRA_KEYWORDS:
        return f"'{name}' is a reserved word of the .cra language"
    return None


def horizon_problem(horizon: int) -> str | None:
    """Why `horizon` cannot be declared, or None if it can."""
    return None if horizon > 0 else "the horizon must be a positive number of steps"


def _default_name(filename: str) -> str:
    stem = re.sub(r"[^A-Za-z0-9_]", "_", Path(filename).stem) or "rm"
    if not re.match(r"[A-Za-z_]", stem):
        stem = "rm_" + stem
    return stem + "_" if stem in CRA_KEYWORDS else stem


def continuing_reason(rm: RewardMachineFile, spec: ir.Spec, rules: _Rules) -> str | None:
    """Why the imported RM is a continuing task (no accepting state reachable), or None."""
    accept = {s.name for s in spec.states if s.kind == "accept"}
    if not rm.terminals:
        return "the RM has no terminal state"
    if not accept:
        return "no transition that can fire enters a terminal state with a positive reward"
    succ: dict[str, set[str]] = {}
    for t in spec.transitions:
        succ.setdefault(t.source, set()).add(t.target)
    seen, stack = {spec.start}, [spec.start]
    while stack:
        for v in succ.get(stack.pop(), ()):
            if v not in seen:
                seen.add(v)
                stack.append(v)
    if not seen & accept:
        return (f"the terminal states entered with a positive reward cannot be reached from "
                f"the initial state {rm.initial}")
    return None


def _check_propositions(rm: RewardMachineFile, declared: Sequence[str],
                        sources: dict[str, str]) -> None:
    errors = []
    for name in declared:
        if name_problem(name) is not None:
            errors.append(Diagnostic("error", f"'{name}' (from --propositions) is not a valid "
                                     ".cra proposition name", Location(rm.file, 1, 1),
                                     code="rm-proposition"))
    for t in rm.transitions:
        for conj in t.formula:
            for lit in conj:
                if lit.prop is not None and lit.prop not in declared:
                    errors.append(Diagnostic(
                        "error", f"proposition '{lit.prop}' is not among the declared "
                        f"propositions {', '.join(declared)}"
                        f"{did_you_mean(lit.prop, declared)}", t.loc, code="rm-proposition"))
    if errors:
        raise CraError(errors, sources)


def _refusal(rm: RewardMachineFile, diag: Diagnostic) -> Diagnostic:
    """The error for a generated spec that `cra check` rejects, in terms of the RM file.

    Continuing tasks are written as `continuing` specs, so no error is expected here; this is
    the last line of defence that keeps an unchecked spec from being written."""
    return Diagnostic("error", "`cra check` rejects the imported spec, so it is not written: "
                      f"{diag.message}", Location(rm.file, 1, 1), code="rm-rejected")


def verify_spec(spec_text: str, rm: RewardMachineFile, sources: dict[str, str]) -> None:
    """Raise `CraError` unless `cra check` accepts the generated spec (warnings are fine)."""
    from cra_lang.lang.check import check
    from cra_lang.lang.parser import parse

    try:
        errors = [d for d in check(parse(spec_text, "<import-rm>")) if d.severity == "error"]
    except CraError as err:
        errors = list(err.diagnostics)
    if errors:
        raise CraError([_refusal(rm, errors[0])], sources)


# ---------------------------------------------------------------------------- import


def import_rm(text: str, filename: str, *, published_fall_off_reward: bool = False,
              propositions: Sequence[str] | None = None, exclusive: bool = False,
              name: str | None = None, horizon: int | None = None,
              verify: bool = True, notices: list[str] | None = None) -> str:
    """Translate reward_machines RM text into `.cra` spec text; raise `CraError` on errors.

    `propositions` (e.g. "abcdefgn" or ["a", "b"]) fixes the alphabet and its order; by default
    it is the sorted set of propositions the formulas mention.  `exclusive` declares that at most
    one proposition holds per step (OfficeWorld).  `published_fall_off_reward` reproduces the
    fall-off reward of the published code (see the module docstring).  With `verify` (the
    default) the result is returned only if `cra check` accepts it.  An RM of a continuing task
    (no rewarding terminal reachable) becomes a `continuing` spec, and why is appended to
    `notices`.  An invalid `name` or `horizon` is a `ValueError`: they are the caller's
    arguments, not the file's.
    """
    for problem in (name_problem(name) if name is not None else None,
                    horizon_problem(horizon) if horizon is not None else None):
        if problem:
            raise ValueError(problem)
    sources = {filename: text}
    rm = parse_rm(text, filename)
    props = list(dict.fromkeys(propositions)) if propositions is not None else rm.propositions()
    _check_propositions(rm, props, sources)
    try:
        fall_off = _fall_off_rewards(rm) if published_fall_off_reward else {}
    except CraError as err:
        raise CraError(err.diagnostics, sources) from None
    terminals = set(rm.terminals)
    normal = sorted({rm.initial} | {t.source for t in rm.transitions}
                    | {t.target for t in rm.transitions if t.target not in terminals})
    rules = _plan_rules(rm, normal, exclusive, fall_off)
    spec = _spec_ir(rm, props, exclusive, name or _default_name(filename), horizon, normal, rules)
    entered = {t.target for t in rules.fired}
    remarks = _remarks(rm, entered)
    why = continuing_reason(rm, spec, rules)
    if why is not None:
        spec = dataclasses.replace(spec, continuing=ir.Continuing(None, _NOWHERE))
        remarks.append(f"Continuing task: {why}; an episode succeeds when its return is "
                       "positive.")
        if notices is not None:
            notices.append(f"{filename}: note: imported as a continuing task ({why}): no "
                           f"accepting state; an episode succeeds when its return is positive")
    out = printer.format_spec(spec, _header(filename, published_fall_off_reward),
                              layout=printer.SECTIONS, lines=rules.lines, remarks=remarks)
    if verify:
        verify_spec(out, rm, sources)
    return out


def import_rm_file(path: str | Path, **kwargs: object) -> str:
    """`import_rm` on a file; the diagnostics name the path as given."""
    return import_rm(read_rm_file(path), str(path), **kwargs)  # type: ignore[arg-type]
