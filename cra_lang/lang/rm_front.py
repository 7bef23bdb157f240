"""`cra import-rm`: reward machines of the reward_machines project as `.cra` specs, without eval.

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

import argparse
import functools
import itertools
import re
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from lark import Lark, Token, Tree
from lark.exceptions import UnexpectedInput

from cra_lang.lang import lark_errors
from cra_lang.lang.diagnostics import CraError, Diagnostic, Location, did_you_mean

FALL_OFF_STATE = "fail"
"""Name of the rejecting terminal that stands for "no formula holds"."""

# Reserved words of grammars/cra.lark: a machine name must avoid them.
CRA_KEYWORDS = frozenset({
    "machine", "horizon", "propositions", "counters", "features", "states", "start", "accept",
    "reject", "on", "otherwise", "do", "reward", "exclusive", "in", "and", "or", "not", "true",
    "false",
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
    text = str(args[0].children[0])
    if re.fullmatch(r"[+-]?[0-9]+", text):
        return int(text)
    return float(text)


def parse_rm(text: str, filename: str) -> RewardMachineFile:
    """Parse an RM file; raise `CraError` with every problem found (duplicates included)."""
    sources = {filename: text}
    try:
        tree = rm_parser().parse(text, start="start")
    except UnexpectedInput as err:
        raise CraError([_syntax_error(err, filename)], sources) from None
    diags: list[Diagnostic] = []
    initial_node = next(c for c in tree.children if c.data == "initial")
    initial_tok = initial_node.children[0]
    terminals_node = next(c for c in tree.children if c.data == "terminals")
    terminals = tuple(dict.fromkeys(int(t) for t in terminals_node.children))
    initial = int(initial_tok)
    initial_loc = _tok_loc(filename, initial_tok)
    if initial in terminals:
        diags.append(Diagnostic("error", f"the initial state {initial} is terminal", initial_loc,
                                ((f"terminal states: {list(terminals)}",
                                  _meta_loc(filename, terminals_node)),), code="rm-initial"))
    used: list[RmTransition] = []
    ignored: list[RmTransition] = []
    first_line: dict[tuple[int, int], RmTransition] = {}
    first_formula: dict[tuple[int, str], RmTransition] = {}
    for node in tree.children:
        if node.data != "transition":
            continue
        src_tok, dst_tok, formula_tok, reward_node = node.children
        formula = _parse_formula(formula_tok, filename, diags)
        reward = _reward(reward_node, filename, diags)
        if formula is None or reward is None:
            continue
        t = RmTransition(int(src_tok), int(dst_tok), formula, str(formula_tok)[1:-1], reward,
                         node.meta.line, _meta_loc(filename, node))
        if t.source in terminals:
            ignored.append(t)
            continue
        prev = first_line.get((t.source, t.target))
        if prev is not None:
            diags.append(Diagnostic(
                "error", f"duplicate transition ({t.source}, {t.target}): line {t.line} would "
                f"silently overwrite line {prev.line} in reward_machines; merge the two "
                "formulas with '|' instead", t.loc,
                ((f"the first line for ({t.source}, {t.target})", prev.loc),),
                code="rm-duplicate"))
            continue
        prev = first_formula.get((t.source, t.formula_text))
        if prev is not None:
            diags.append(Diagnostic(
                "error", f"duplicate formula '{t.formula_text}' out of state {t.source}: line "
                f"{t.line} would silently overwrite line {prev.line} in the formula-keyed "
                "reward_machines loader; remove one of them", t.loc,
                ((f"the first line with this formula out of {t.source}", prev.loc),),
                code="rm-duplicate"))
            continue
        first_line[(t.source, t.target)] = t
        first_formula[(t.source, t.formula_text)] = t
        used.append(t)
    if diags:
        raise CraError(diags, sources)
    return RewardMachineFile(filename, initial, initial_loc, terminals, tuple(used),
                             tuple(ignored))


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


def _render_lit(lit: Literal) -> str:
    return lit.prop if lit.positive else f"not {lit.prop}"  # type: ignore[return-value]


def _render_dnf(dnf: Dnf) -> str:
    """DNF as a .cra guard; `and` binds tighter than `or`, parentheses added for readability."""
    dnf = _simplify(dnf)
    if not dnf:
        return "false"
    if any(not c for c in dnf):
        return "true"
    if len(dnf) == 1:
        return " and ".join(_render_lit(lit) for lit in dnf[0])
    return " or ".join(
        " and ".join(_render_lit(lit) for lit in c) if len(c) == 1
        else "(" + " and ".join(_render_lit(lit) for lit in c) + ")" for c in dnf)


def _render_guard(own: Dnf, excluded: Sequence[Conj]) -> str:
    """`own and not (e1 or e2 ...)` as flat as precedence allows (`not a and not b` if simple)."""
    base = _render_dnf(own)
    excluded = [c for c in dict.fromkeys(_simplify(tuple(excluded))) if c]
    if not excluded:
        return base
    if all(len(c) == 1 for c in excluded):
        neg = " and ".join(_render_lit(Literal(c[0].prop, not c[0].positive)) for c in excluded)
    else:
        neg = f"not ({_render_dnf(tuple(excluded))})"
    if base == "true":
        return neg
    if len(_simplify(own)) > 1:
        base = f"({base})"
    return f"{base} and {neg}"


def _format_number(x: float) -> str:
    if isinstance(x, int) or float(x).is_integer():
        return str(int(x))
    return repr(float(x))


# ---------------------------------------------------------------------------- import


def _default_name(filename: str) -> str:
    stem = re.sub(r"[^A-Za-z0-9_]", "_", Path(filename).stem) or "rm"
    if not re.match(r"[A-Za-z_]", stem):
        stem = "rm_" + stem
    return stem + "_" if stem in CRA_KEYWORDS else stem


def _check_propositions(rm: RewardMachineFile, declared: Sequence[str], sources: dict[str, str],
                        text: str) -> None:
    errors = []
    for name in declared:
        if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", name) or name in CRA_KEYWORDS:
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


def import_rm(text: str, filename: str, *, published_fall_off_reward: bool = False,
              propositions: Sequence[str] | None = None, exclusive: bool = False,
              name: str | None = None, horizon: int | None = None) -> str:
    """Translate reward_machines RM text into `.cra` spec text; raise `CraError` on errors.

    `propositions` (e.g. "abcdefgn" or ["a", "b"]) fixes the alphabet and its order; by default
    it is the sorted set of propositions the formulas mention.  `exclusive` declares that at most
    one proposition holds per step (OfficeWorld).  `published_fall_off_reward` reproduces the
    fall-off reward of the published code (see the module docstring).
    """
    sources = {filename: text}
    rm = parse_rm(text, filename)
    props = list(dict.fromkeys(propositions)) if propositions is not None else rm.propositions()
    _check_propositions(rm, props, sources, text)

    terminals = set(rm.terminals)
    by_state: dict[int, list[RmTransition]] = {}
    for t in rm.transitions:
        by_state.setdefault(t.source, []).append(t)
    normal = sorted({rm.initial} | set(by_state) | {t.target for t in rm.transitions
                                                    if t.target not in terminals})

    fall_off: dict[int, tuple[float, RmTransition | None]] = {}
    if published_fall_off_reward:
        errors = []
        for u, ts in by_state.items():
            into = [t for t in ts if t.target in terminals]
            if len(into) > 1:
                errors.append(Diagnostic(
                    "error", f"--published-fall-off-reward: state {u} has transitions into "
                    f"terminals {into[0].target} and {into[1].target}, which the published code "
                    f"merges into one (line {into[1].line} overwrites line {into[0].line}); "
                    "this cannot be reproduced faithfully", into[1].loc,
                    (("the other transition", into[0].loc),), code="rm-published"))
            elif into:
                fall_off[u] = (into[0].reward, into[0])
        if errors:
            raise CraError(errors, sources)

    def sname(u: int) -> str:
        return f"u{u}"

    # -- transitions, state by state, with first-match turned into exclusive guards
    rule_lines: list[tuple[str, str, str]] = []  # (lhs, rhs, trailing comment); lhs "" = comment
    needs_fail = False
    fired: list[RmTransition] = []  # the transitions that can fire
    for u in normal:
        ts = by_state.get(u, [])
        mentioned = sorted({lit.prop for t in ts for c in t.formula for lit in c
                            if lit.prop is not None})
        labels = _labels(mentioned, exclusive)
        covered: set[frozenset[str]] = set()
        live: list[tuple[RmTransition, set[frozenset[str]] | None]] = []
        for t in ts:
            if labels is not None:
                holds = {lab for lab in labels if eval_dnf(t.formula, lab)}
                if not holds - covered:
                    why = ("its formula is unsatisfiable" if not holds else
                           "earlier formulas of this state already match all its inputs")
                    rule_lines.append(("", "", f"line {t.line}: ({t.source}, {t.target}, "
                                       f"'{t.formula_text}') never fires: {why}"))
                    continue
                excluded = [c for e, _ in live for c in e.formula
                            if any(eval_dnf((c,), lab) for lab in holds)]
                covered |= holds
            else:
                holds = None
                excluded = [c for e, _ in live for c in e.formula
                            if _overlap((c,), t.formula, exclusive)]
            live.append((t, holds))
            fired.append(t)
            lhs = f"{sname(u)} -> {sname(t.target)}"
            rhs = "on " + _render_guard(t.formula, excluded)
            if t.reward != 0:
                rhs += f" reward {_format_number(t.reward)}"
            rule_lines.append((lhs, rhs, f"line {t.line}"))
        if labels is None or set(labels) - covered:
            needs_fail = True
            reward, via = fall_off.get(u, (0, None))
            rhs = "otherwise"
            note = "no formula holds: falls off the RM"
            if reward != 0:
                rhs += f" reward {_format_number(reward)}"
                note += f" (published-code reward of line {via.line})"  # type: ignore[union-attr]
            rule_lines.append((f"{sname(u)} -> {FALL_OFF_STATE}", rhs, note))

    entered = {t.target for t in fired if t.target in terminals}
    accept = sorted(u for u in entered if any(t.reward > 0 for t in fired if t.target == u))
    reject = sorted(entered - set(accept))

    # -- text
    fall_off_text = ("0" if not published_fall_off_reward
                     else "0, or with the published code's reward (--published-fall-off-reward)")
    out: list[str] = [
        f"# Imported from {filename}",
        "# (reward_machines RM format, Toro Icarte et al., JAIR 2022) by `cra import-rm`;",
        "# edit the source and re-import rather than editing this file.",
        "# RM state N is uN.  The RM's first-match order is made explicit: later guards",
        "# exclude the earlier ones that overlap them.  When no formula holds, the episode",
        f"# ends in '{FALL_OFF_STATE}' with reward {fall_off_text}.",
        "# Accepting: terminals entered with a positive reward; all other terminals reject.",
    ]
    out += ["", f"machine {name or _default_name(filename)}"]
    if horizon is not None:
        out.append(f"horizon {horizon}")
    out += ["", f"propositions {', '.join(props)}" + (" exclusive" if exclusive else ""), ""]
    out.append(f"states {', '.join(sname(u) for u in normal)}")
    out.append(f"start {sname(rm.initial)}")
    if accept:
        out.append(f"accept {', '.join(sname(u) for u in accept)}")
    rejects = [sname(u) for u in reject] + ([FALL_OFF_STATE] if needs_fail else [])
    if rejects:
        out.append(f"reject {', '.join(rejects)}")
    unused = [u for u in rm.terminals if u not in entered]
    if unused:
        out.append(f"# terminal state(s) {', '.join(map(str, unused))} of line 2: never entered, "
                   "left out")
    for t in rm.ignored:
        out.append(f"# line {t.line}: ({t.source}, {t.target}, '{t.formula_text}') leaves a "
                   "terminal state: ignored")
    out.append("")
    width_l = max((len(lhs) for lhs, _, _ in rule_lines if lhs), default=0)
    width_r = max((len(rhs) for lhs, rhs, _ in rule_lines if lhs), default=0)
    for lhs, rhs, note in rule_lines:
        if not lhs:
            out.append(f"# {note}")
        else:
            out.append(f"{lhs.ljust(width_l)} {rhs.ljust(width_r)}  # {note}".rstrip())
    return "\n".join(out) + "\n"


def import_rm_file(path: str | Path, **kwargs: object) -> str:
    """`import_rm` on a file; the diagnostics name the path as given."""
    p = Path(path)
    return import_rm(p.read_text(encoding="utf-8"), str(path), **kwargs)  # type: ignore[arg-type]


# ---------------------------------------------------------------------------- CLI entry

HELP = "import a reward_machines RM text file (t1.txt ...) as a .cra spec"


def _split_props(value: str) -> list[str]:
    """'abcdefgn' (one-character propositions) or 'a,b,c' (names)."""
    if "," in value or " " in value:
        return [p for p in re.split(r"[,\s]+", value) if p]
    return list(value)


def add_import_rm_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of `cra import-rm`, for `cra_lang.cli.main` to attach to its subparser."""
    parser.add_argument("file", help="reward_machines RM text file (e.g. t1.txt)")
    parser.add_argument("-o", "--output", help="output .cra file (default: standard output)")
    parser.add_argument("--published-fall-off-reward", action="store_true",
                        help="reproduce the published reward_machines code: a fall-off pays the "
                        "reward of the state's transition into a terminal (default: 0)")
    parser.add_argument("--propositions", type=_split_props, default=None,
                        help="the alphabet, e.g. abcdefgn or a,b,c (default: those used)")
    parser.add_argument("--exclusive", action="store_true",
                        help="at most one proposition holds per step (OfficeWorld)")
    parser.add_argument("--name", default=None, help="machine name (default: from the file)")
    parser.add_argument("--horizon", type=int, default=None, help="episode length to declare")


def main_import_rm(args: argparse.Namespace) -> int:
    """Run `cra import-rm` with parsed arguments; 0 on success, 1 on diagnostics, 2 on I/O."""
    try:
        text = Path(args.file).read_text(encoding="utf-8")
    except OSError as err:
        print(f"{args.file}: error: {err.strerror or err}", file=sys.stderr)
        return 2
    try:
        spec = import_rm(text, args.file,
                         published_fall_off_reward=getattr(args, "published_fall_off_reward",
                                                           False),
                         propositions=getattr(args, "propositions", None),
                         exclusive=getattr(args, "exclusive", False),
                         name=getattr(args, "name", None),
                         horizon=getattr(args, "horizon", None))
    except CraError as err:
        print(err.render(), file=sys.stderr)
        return 1
    output = getattr(args, "output", None)
    if output:
        Path(output).write_text(spec, encoding="utf-8")
    else:
        sys.stdout.write(spec)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """`python -m cra_lang.lang.rm_front FILE ...`, usable before the `cra` CLI wires it in."""
    parser = argparse.ArgumentParser(prog="cra import-rm", description=__doc__.splitlines()[0])
    add_import_rm_arguments(parser)
    return main_import_rm(parser.parse_args(argv))


# The `cra_lang.cli.<name>` plugin protocol of `cra_lang.cli.main` (HELP, add_arguments, run).
add_arguments = add_import_rm_arguments
run = main_import_rm

if __name__ == "__main__":
    raise SystemExit(main())
