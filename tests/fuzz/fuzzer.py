"""A seeded, grammar-aware fuzzer of the language front end and the core commands.

Seeds are the shipped specs (specs/**/*.cra) and specs generated from a seed (`generate`).  A
case applies a few token-level mutations to a seed (delete, duplicate or swap tokens, extreme
numbers, unknown names and keywords, deep nesting, long chains, duplicated statements, odd
characters) and runs `cra check`, and when that accepts, `cra compile` and `cra simulate` on a
short random trace, in-process through `cra_lang.cli.main.main` with output captured.

A case fails when an exit code is outside {0, 1, 2}, when the output holds a traceback or
"internal error", when it runs past the per-case time limit, or when `check` accepts a spec
that `compile` or `simulate` then rejects (`simulate` may refuse reward terms over features:
that is its documented limit, exit 1).  `tests/fuzz/test_fuzz.py` runs a few hundred cases in
CI; `scripts/fuzz.py` runs the same fuzzer for as many as asked.
"""

from __future__ import annotations

import contextlib
import io
import random
import re
import signal
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*|[0-9]+(?:\.[0-9]+)?(?:[eE][+-]?[0-9]+)?|->|\+=|-="
                   r"|==|!=|\S")
KEYWORDS = ("machine", "horizon", "propositions", "counters", "features", "states", "start",
            "accept", "reject", "on", "otherwise", "do", "reward", "or", "and", "not", "true",
            "false", "exclusive", "in")
EXTREME_NUMBERS = (
    "0", "1", "2", "00", "007", "9223372036854775807", "9223372036854775808",
    "4611686018427387903", "4611686018427387904", "1000000000000000000000000000000",
    "9" * 45, "1e400", "1e-400", "1e308", "1.7976931348623157e308", "0.5", "3.0e-5", "-1",
)
ODD_TEXT = ("\ufeff", "\x00", "\t", "\r", "\u2028", "é", "💥", "\\", "\"", "'", "@", ";", "{")
VOCABULARY = ("(", ")", ",", "[", "]", "=", "->", "+=", "-=", "==", "!=", "+", "-", "*", "/",
              "^", "0", "1", "-1", *KEYWORDS)


def shipped_specs() -> list[tuple[str, str]]:
    return [(str(p.relative_to(ROOT)), p.read_text(encoding="utf-8"))
            for p in sorted(ROOT.glob("specs/**/*.cra"))]


# ---------------------------------------------------------------------------- generated specs
def _guard(rng: random.Random, props: list[str], counters: list[str], depth: int = 0) -> str:
    r = rng.random()
    if depth >= 3 or r < 0.35:
        atoms = [*props, *(f"{c} {rng.choice(['==', '!='])} 0" for c in counters), "true"]
        return rng.choice(atoms)
    if r < 0.5:
        return f"not {_guard(rng, props, counters, depth + 1)}"
    op = rng.choice([" and ", " or "])
    parts = [_guard(rng, props, counters, depth + 1) for _ in range(rng.randint(2, 3))]
    return "(" + op.join(parts) + ")"


def _term(rng: random.Random, features: list[str], depth: int = 0) -> str:
    r = rng.random()
    if depth >= 2 or r < 0.4:
        pool = [rng.choice(["1", "-1", "0.5", "2", "10", "1e3"]), *features]
        return rng.choice(pool)
    if r < 0.7:
        op = rng.choice([" + ", " - ", " * "])
        return "(" + op.join(_term(rng, features, depth + 1) for _ in range(2)) + ")"
    if rng.random() < 0.5:
        return f"abs({_term(rng, features, depth + 1)})"
    args = ", ".join(_term(rng, features, depth + 1) for _ in range(rng.randint(2, 3)))
    return f"{rng.choice(['min', 'max'])}({args})"


def _amount(rng: random.Random) -> int:
    """Mostly small; one in ten at the edge of the counters' range."""
    if rng.random() < 0.9:
        return rng.randint(1, 3)
    return rng.choice([10**6, 2**40, 2**61, 2**62 - 1])


def generate(rng: random.Random) -> str:
    """A spec that is deterministic and complete by construction (each rule's guard excludes
    the earlier ones, and every state has an `otherwise`); numbers range from small to the
    edge of what counters hold, so `check` sometimes refuses them (which is correct)."""
    props = [f"p{i}" for i in range(rng.randint(1, 4))]
    counters = [f"c{i}" for i in range(rng.randint(0, 2))]
    features = ["x"] if rng.random() < 0.2 else []
    states = [f"s{i}" for i in range(rng.randint(1, 4))]
    inits = [rng.choice([0, 0, 0, 1, 5, 2**61]) if rng.random() < 0.95 else 2**62 - 1
             for _ in counters]
    lines = [f"machine gen{rng.randrange(10**6)}"]
    if rng.random() < 0.8:
        lines.append(f"horizon {rng.choice([1, 10, 100, 100, 1000, 10**6, 2**31, 2**62 - 1])}")
    lines.append(f"propositions {', '.join(props)}{' exclusive' if rng.random() < 0.5 else ''}")
    if counters:
        lines.append("counters " + ", ".join(f"{c} = {v}" for c, v in zip(counters, inits,
                                                                           strict=True)))
    if features:
        lines.append("features x in [0, 1]")
    lines += [f"states {', '.join(states)}", f"start {states[0]}", "accept done"]
    targets = [*states, "done"]
    for i, s in enumerate(states):
        earlier: list[str] = []
        for _ in range(rng.randint(0, 3)):
            g = _guard(rng, props, counters)
            guard = f"({g}) and not ({' or '.join(earlier)})" if earlier else g
            earlier.append(g)
            lines.append(f"{s} -> {rng.choice(targets)} on {guard}{_tail(rng, counters, features)}")
        nxt = targets[i + 1]
        lines.append(f"{s} -> {nxt} otherwise{_tail(rng, counters, features)}")
    return "\n".join(lines) + "\n"


def _tail(rng: random.Random, counters: list[str], features: list[str]) -> str:
    out = ""
    ups = [c for c in counters if rng.random() < 0.5]
    if ups:
        out += " do " + ", ".join(f"{c} {rng.choice(['+=', '-='])} {_amount(rng)}" for c in ups)
    if rng.random() < 0.5:
        out += f" reward {_term(rng, features)}"
    return out


# ---------------------------------------------------------------------------- mutations
def tokens(text: str) -> list[str]:
    """Tokens of a spec, comments dropped (the language ignores whitespace and comments)."""
    return TOKEN.findall(re.sub(r"#[^\n]*", "", text))


def untokenize(toks: list[str]) -> str:
    """Tokens back to text: one statement per line, so diagnostics have short lines."""
    out: list[str] = []
    for i, t in enumerate(toks):
        starts = t in KEYWORDS[:9] or (i + 1 < len(toks) and toks[i + 1] == "->")
        out.append(("\n" if starts and out else " ") + t)
    return "".join(out).lstrip() + "\n"


def _is_name(t: str) -> bool:
    return bool(re.fullmatch(r"[A-Za-z_]\w*", t)) and t not in KEYWORDS


def _is_number(t: str) -> bool:
    return t[:1].isdigit()


def _pick(rng: random.Random, toks: list[str], pred) -> int | None:
    idx = [i for i, t in enumerate(toks) if pred(t)]
    return rng.choice(idx) if idx else None


def _size(rng: random.Random, max_size: int) -> int:
    """Mostly small, sometimes long: log-uniform in [1, max_size]."""
    return max(1, int(max_size ** rng.random()))


def _contexts(toks: list[str]) -> list[str | None]:
    """Per token: 'guard' after `on`, 'reward' after `reward`, else None (one forward pass)."""
    out: list[str | None] = []
    where: str | None = None
    for t in toks:
        if t == "on":
            where = "guard"
        elif t == "reward":
            where = "reward"
        elif t in ("do", "->", "otherwise") or t in KEYWORDS[:9]:
            where = None
        out.append(where)
    return out


def mutate(rng: random.Random, toks: list[str], max_size: int) -> list[str]:
    """One token-level mutation (chosen at random; some need a place that may be missing)."""
    toks = list(toks)
    if not toks:
        return list(rng.choice(VOCABULARY))
    kind = rng.randrange(13)
    i = rng.randrange(len(toks))
    n = _size(rng, max_size)
    where = _contexts(toks)
    guard_atom = [j for j, t in enumerate(toks) if where[j] == "guard" and _is_name(t)]
    reward_num = [j for j, t in enumerate(toks) if where[j] == "reward" and _is_number(t)]
    if kind == 0:
        del toks[i]
    elif kind == 1:
        toks.insert(i, toks[i])
    elif kind == 2:
        j = rng.randrange(len(toks))
        toks[i], toks[j] = toks[j], toks[i]
    elif kind == 3 and (j := _pick(rng, toks, _is_number)) is not None:
        toks[j] = rng.choice(EXTREME_NUMBERS)
    elif kind == 4 and (j := _pick(rng, toks, _is_name)) is not None:
        names = [t for t in toks if _is_name(t)]
        toks[j] = rng.choice([*names, "zz_unknown", "x" * n, *KEYWORDS])
    elif kind == 5:
        toks.insert(i, rng.choice(VOCABULARY))
    elif kind == 6 and guard_atom:
        j = rng.choice(guard_atom)
        wrap = rng.choice([("not (", ")"), ("(", ")"), ("not not", "")])
        toks[j:j + 1] = [wrap[0]] * n + [toks[j]] + [wrap[1]] * n
    elif kind == 7 and guard_atom:
        j = rng.choice(guard_atom)
        op = rng.choice(["or", "and"])
        toks[j:j + 1] = ["(", *[x for _ in range(n) for x in (toks[j], op)][:-1], ")"]
    elif kind == 8 and reward_num:
        j = rng.choice(reward_num)
        wrap = rng.choice([("abs(", ")"), ("-", ""), ("(", ")"), ("2 ^", "")])
        toks[j:j + 1] = [wrap[0]] * n + [toks[j]] + [wrap[1]] * n
    elif kind == 9 and reward_num:
        j = rng.choice(reward_num)
        op = rng.choice(["+", "-", "*", "/"])
        toks[j:j + 1] = [x for _ in range(n) for x in (toks[j], op)][:-1]
    elif kind == 10 and "->" in toks:
        starts = [j - 1 for j, t in enumerate(toks) if t == "->" and j > 0]
        a = rng.choice(starts)
        b = next((s for s in starts if s > a), len(toks))
        toks[b:b] = toks[a:b] * rng.randint(1, 3)
    elif kind == 11:
        del toks[rng.randrange(len(toks) + 1):]
    else:
        toks.insert(i, rng.choice(ODD_TEXT))
    return toks


# ---------------------------------------------------------------------------- running a case
class CaseTimeout(BaseException):
    """Raised by the alarm inside a command; a BaseException so that `main` cannot turn it
    into an exit code."""


@contextlib.contextmanager
def time_limit(seconds: float) -> Iterator[None]:
    def fire(signum, frame):
        raise CaseTimeout

    old = signal.signal(signal.SIGALRM, fire)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)


def run_cli(argv: list[str]) -> tuple[int, str]:
    """`cra ARGV` in-process: (exit code, stdout + stderr)."""
    from cra_lang.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as e:  # argparse usage errors
            code = e.code if isinstance(e.code, int) else 2
    return code, out.getvalue() + err.getvalue()


@dataclass
class Outcome:
    name: str
    codes: dict[str, int] = field(default_factory=dict)
    problem: str | None = None  # None: the tools behaved
    seconds: float = 0.0


def _trace(rng: random.Random, text: str) -> str:
    """A short random trace over the propositions the spec declares (or '-')."""
    from cra_lang.lang.parser import parse

    props = [p.name for p in parse(text).propositions]
    picks = [rng.choice(["-", *props]) for _ in range(rng.randint(1, 8))]
    return " ".join(picks)


def check_case(name: str, text: str, rng: random.Random, limit: float = 20.0,
               workdir: Path | None = None) -> Outcome:
    """Run check, then (if ok) compile and simulate; say what, if anything, went wrong."""
    outcome = Outcome(name)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(dir=workdir) as tmp:
        path = Path(tmp) / "case.cra"
        path.write_text(text, encoding="utf-8", errors="surrogatepass")
        steps: list[tuple[str, list[str]]] = [("check", ["check", str(path)])]
        try:
            with time_limit(limit):
                outcome.problem = _run_steps(outcome, steps, path, text, rng)
        except CaseTimeout:
            outcome.problem = f"hang: over {limit:g} s in {list(outcome.codes) or ['check']}"
    outcome.seconds = time.perf_counter() - t0
    return outcome


def _run_steps(outcome: Outcome, steps, path: Path, text: str, rng: random.Random) -> str | None:
    emit = rng.choice(["summary", "json", "dot", "python"])
    for cmd, argv in steps:
        code, output = run_cli(argv)
        outcome.codes[cmd] = code
        if code not in (0, 1, 2):
            return f"{cmd}: exit {code}: {output[-300:]}"
        if "Traceback" in output or "internal error" in output:
            return f"{cmd}: {output[-300:]}"
        if cmd == "check" and code == 0:
            steps.append(("compile", ["compile", str(path), "--emit", emit]))
            steps.append(("simulate", ["simulate", str(path), "--trace", _trace(rng, text)]))
        elif cmd == "compile" and code != 0:
            return f"check ok but compile exit {code}: {output[-300:]}"
        elif cmd == "simulate" and code != 0 and "constant rewards only" not in output:
            return f"check ok but simulate exit {code}: {output[-300:]}"
    return None


def cases(n: int, seed: int, max_size: int = 300) -> Iterator[tuple[str, str]]:
    """`n` (name, text) cases: mutants of shipped and generated specs, 1 to 3 mutations each."""
    rng = random.Random(seed)
    shipped = shipped_specs()
    for i in range(n):
        if rng.random() < 0.5:
            name, text = rng.choice(shipped)
        else:
            name, text = f"generated#{i}", generate(rng)
        toks = tokens(text)
        muts = rng.choice([0, 1, 1, 2, 3])
        for _ in range(muts):
            toks = mutate(rng, toks, max_size)
        yield f"{name} +{muts} mutation(s) [case {i}, seed {seed}]", (
            untokenize(toks) if muts else text)
