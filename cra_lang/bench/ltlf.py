"""`cra bench ltlf`: the LTLf front end's construction time and DFA sizes, side by side with
ltlf2dfa + MONA where both are installed (`pip install ltlf2dfa`, `apt-get install mona`).

Families of formulas, each at several sizes n (the formulas the users of LTLf reward machines
write, and the ones that make MONA blow up):

* seq n:   F(p1 & F(p2 & ... F pn))          a sequence of n eventualities
* conj n:  F p1 & ... & F pn                 n eventualities in any order (2^n states)
* resp n:  G(p1 -> F q1) & ... & G(pn -> F qn)
* until n: p1 U (p2 U (... U pn))
* next n:  G(p -> X^n q)                     a delayed response (2^n states)
* office:  the four OfficeWorld tasks (specs/officeworld/rm_t*.cra) as formulas

Every alphabet is the free one (2^props labels, as MONA's), built symbolically.  Per case: the
states of our minimal DFA, our construction time (parse, progression, minimisation), MONA's
states, its time (ltlf2dfa's translation to MONA's input plus the `mona` run's wall time; its
sympy post-processing of the DOT text is left out) and MONA's peak resident memory (run from a
small launcher, `mona_launcher.py`, whose own ~9 MB is in the figure; none is known for a run
killed at the timeout).  Before timing,
the two DFAs are checked for the same language on non-empty traces (a product search over
their guards); ltlf2dfa accepts the empty trace for formulas such as `G a`, so MONA's states
are also given for its language less the empty trace, re-minimised (`mona_nonempty`), which
is the number ours must equal: a difference in either stops the benchmark (exit 1) before
anything is timed.  Timing is interleaved rounds, medians.

`main(argv)` prints a Markdown table (`--json`: the JSON result).
"""

from __future__ import annotations

import argparse
import functools
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass

from cra_lang.bench.common import BenchError
from cra_lang.bench.timing import interleaved_runs
from cra_lang.lang.bdd import FALSE
from cra_lang.lang.ltlf import (
    Dfa,
    Formula,
    LBinary,
    LConst,
    LProp,
    LUnary,
    minimal_dfa,
    minimise,
    parse_formula,
)

SIZES = {"seq": (2, 5, 10, 20, 30), "conj": (2, 4, 6, 8, 10), "resp": (1, 2, 4, 6),
         "until": (2, 5, 10, 20), "next": (1, 2, 4, 6, 8), "office": (1, 2, 3, 4)}
OFFICE = {1: "F(f & F g) & G !n", 2: "F(e & F g) & G !n",
          3: "F(e & F g) & F(f & F g) & G !n", 4: "F(a & F(b & F(c & F d))) & G !n"}
"""specs/officeworld/rm_t1_coffee, rm_t2_mail, rm_t3_coffee_mail and rm_t4_patrol."""


def formula(family: str, n: int) -> str:
    """The text of a family's formula at size n."""
    if family == "seq":
        text = f"p{n}"
        for i in range(n - 1, 0, -1):
            text = f"p{i} & F({text})"
        return f"F({text})"
    if family == "conj":
        return " & ".join(f"F p{i}" for i in range(1, n + 1))
    if family == "resp":
        return " & ".join(f"G(p{i} -> F q{i})" for i in range(1, n + 1))
    if family == "until":
        text = f"p{n}"
        for i in range(n - 1, 0, -1):
            text = f"p{i} U ({text})"
        return text
    if family == "next":
        return f"G(p -> {'X ' * n}q)"
    if family == "office":
        return OFFICE[n]
    raise ValueError(f"unknown family {family!r}")


# ---------------------------------------------------------------------------- MONA's side


def mona_available() -> str | None:
    """None when `mona` and `ltlf2dfa` are both installed, else what is missing."""
    missing = []
    if shutil.which("mona") is None:
        missing.append("the `mona` program (Debian: apt-get install mona)")
    try:
        import ltlf2dfa  # noqa: F401
    except ImportError:
        missing.append("the `ltlf2dfa` package (pip install ltlf2dfa)")
    return " and ".join(missing) if missing else None


def to_ltlf2dfa(f: Formula) -> str:
    """ltlf2dfa's syntax for a formula, every binary operator parenthesised (its precedence
    of U and R differs from ours)."""
    from cra_lang.lang.ir import fold
    from cra_lang.lang.ltlf import kids

    def combine(n: Formula, args: list[str]) -> str:
        if isinstance(n, LConst):
            return "true" if n.value else "false"
        if isinstance(n, LProp):
            return n.name
        if isinstance(n, LUnary):
            return f"{n.op}({args[0]})"
        assert isinstance(n, LBinary)
        return f"({args[0]} {n.op} {args[1]})"

    return fold(f, kids, combine)


@dataclass
class MonaRun:
    """One run of ltlf2dfa + MONA: its status, seconds, peak memory and raw output."""

    status: str  # "ok", "timeout", "out of memory", "failed"
    seconds: float
    peak_kib: int
    output: str


LAUNCHER = os.path.join(os.path.dirname(os.path.abspath(__file__)), "mona_launcher.py")
"""The small process MONA is run from (see its docstring: why its peak RSS is honest)."""


def _launch(argv: list[str], timeout: float, memory_bytes: int, out_path: str
            ) -> tuple[str, float, int, int]:
    """(status, seconds, peak KiB, exit status) of one program run through the launcher."""
    report = out_path + ".rusage"
    t0 = time.perf_counter()
    with open(out_path, "w", encoding="utf-8") as out:
        proc = subprocess.Popen([sys.executable, "-S", LAUNCHER, str(memory_bytes), report,
                                 *argv], stdout=out,
                                stderr=subprocess.STDOUT, start_new_session=True)
        try:
            proc.wait(timeout)
            status = "ok"
        except subprocess.TimeoutExpired:
            status = "timeout"
        finally:  # a timeout, or an interrupted benchmark: MONA goes with its launcher
            if proc.poll() is None:
                os.killpg(proc.pid, 9)
                proc.wait()
    seconds = time.perf_counter() - t0  # the launcher's own figure when it wrote one
    try:
        with open(report, encoding="utf-8") as f:
            peak_s, code_s, seconds_s = f.read().split()
        peak, code, seconds = int(peak_s), int(code_s), float(seconds_s)
    except (OSError, ValueError):
        peak, code = 0, -1
    return status, seconds, peak, code


@functools.cache
def launcher_kib() -> int:
    """The peak RSS of a trivial program run through the launcher: its own share of MONA's
    figure."""
    with tempfile.TemporaryDirectory() as d:
        return _launch(["true"], 30, 1 << 30, os.path.join(d, "out"))[2]


@functools.cache
def _ltlf2dfa_parser():
    from ltlf2dfa.parser.ltlf import LTLfParser

    return LTLfParser()


def run_mona(f: Formula, timeout: float, memory_bytes: int) -> MonaRun:
    """Translate with ltlf2dfa (its own parser and MONA program) and run `mona -q -u -w`,
    under a wall-clock timeout and an address-space limit; peak RSS from MONA's rusage."""
    from ltlf2dfa.base import MonaProgram

    parser = _ltlf2dfa_parser()  # built once, as a caller translating many formulas would
    t0 = time.perf_counter()
    program = MonaProgram(parser(to_ltlf2dfa(f))).mona_program()
    translate = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "automaton.mona")
        with open(path, "w", encoding="utf-8") as fh:
            fh.write(program)
        out_path = os.path.join(d, "out.txt")
        status, seconds, peak, code = _launch(["mona", "-q", "-u", "-w", path], timeout,
                                              memory_bytes, out_path)
        with open(out_path, encoding="utf-8", errors="replace") as fh:
            text = fh.read()
    seconds += translate
    if status == "timeout":
        return MonaRun("timeout", seconds, peak, text)
    if "Transitions:" not in text and "unsatisfiable" not in text:
        oom = code != 0 and ("memory" in text.lower() or "alloc" in text.lower()
                             or os.WIFSIGNALED(code))
        return MonaRun("out of memory" if oom else "failed", seconds, peak, text)
    return MonaRun("ok", seconds, peak, text)


def mona_dfa(output: str, like: Dfa) -> Dfa:
    """MONA's DFA (its technical state 0 dropped, state 1 initial, as ltlf2dfa reads it) in
    the BDD manager and variable order of `like`, so that the two can be compared."""
    lines = output.splitlines()
    names: list[str] = []
    accepting: set[int] = set()
    edges: dict[tuple[int, int], int] = {}
    bdd = like.bdd
    level = {v: i for i, v in enumerate(like.variables)}
    for line in lines:
        if line.startswith("DFA for formula with free variables:"):
            names = [v.lower() for v in line.split(":", 1)[1].split()]
        elif line.startswith("Accepting states:"):
            accepting = {int(x) for x in line.split(":", 1)[1].split()}
        elif line.startswith("State "):
            head, target = line.split("->")
            src = int(head.split()[1].rstrip(":"))
            bits = head.split(":", 1)[1].strip()
            dst = int(target.split()[1])
            if src == 0:
                continue
            cube = {}
            for name, b in zip(names, bits, strict=False):
                if b in "01":
                    cube[level[name]] = b == "1"
            g = bdd.cube(cube)
            key = (src - 1, dst - 1)
            edges[key] = bdd.disj(edges[key], g) if key in edges else g
    n = 1 + max((max(a, b) for a, b in edges), default=0)
    rows: list[list[tuple[int, int]]] = [[] for _ in range(n)]
    for (a, b), g in sorted(edges.items()):
        rows[a].append((b, g))
    acc = [i + 1 in accepting for i in range(n)]
    return Dfa(like.variables, like.exclusive, bdd, 0, acc, rows)


def without_empty_trace(dfa: Dfa) -> Dfa:
    """The minimal DFA of the same language less the empty trace."""
    if not dfa.accepting[dfa.start]:
        return minimise(dfa)
    n = dfa.size
    rows = [*dfa.rows, list(dfa.rows[dfa.start])]
    return minimise(Dfa(dfa.variables, dfa.exclusive, dfa.bdd, n, [*dfa.accepting, False],
                        rows))


def same_language(a: Dfa, b: Dfa) -> list[int] | None:
    """None when the two DFAs (one BDD manager) accept the same non-empty traces, else the
    pair of states, reached after at least one letter, where they first disagree."""
    bdd = a.bdd
    seen = set()
    todo = [(a.start, b.start)]
    first = True
    while todo:
        i, j = todo.pop()
        if not first and a.accepting[i] != b.accepting[j]:
            return [i, j]
        first = False
        for i2, g in a.rows[i]:
            for j2, h in b.rows[j]:
                if bdd.conj(g, h) != FALSE and (i2, j2) not in seen:
                    seen.add((i2, j2))
                    todo.append((i2, j2))
    # a pair reached again after a letter that is also the start pair is checked above
    for i, j in seen:
        if a.accepting[i] != b.accepting[j]:
            return [i, j]
    return None


# ---------------------------------------------------------------------------- the benchmark


def _case(family: str, n: int, repeats: int, mona: bool, timeout: float,
          memory: int, say) -> dict:
    text = formula(family, n)
    f = parse_formula(text)
    ours = minimal_dfa(f)
    row = {"family": family, "n": n, "formula": text, "states": ours.size,
           "transitions": ours.transitions}
    runs = {"ours": lambda _r: _timed(lambda: minimal_dfa(parse_formula(text)))}
    if mona:
        first = run_mona(f, timeout, memory)
        row["mona_status"] = first.status
        row["mona_peak_mib"] = round(first.peak_kib / 1024, 1)
        if first.status == "ok":
            theirs = mona_dfa(first.output, ours)
            row["mona_states"] = theirs.size
            row["mona_nonempty"] = without_empty_trace(theirs).size
            row["same_language"] = same_language(ours, theirs) is None
            if not row["same_language"] or row["mona_nonempty"] != ours.size:
                how = ("accept different traces" if not row["same_language"] else
                       "differ in size")
                raise BenchError(f"{family} {n} ({text}): our DFA ({ours.size} states) and "
                                 f"MONA's ({row['mona_nonempty']} on non-empty traces) {how}")
            peaks = [first.peak_kib]

            def again(_r: int) -> float:
                r = run_mona(f, timeout, memory)
                peaks.append(r.peak_kib)
                return r.seconds

            runs["mona"] = again
        else:
            row["mona_seconds"] = round(first.seconds, 3)
    say(f"{family} {n}")
    timings = interleaved_runs(runs, repeats)
    row["seconds"] = timings["ours"].median
    if "mona" in timings:
        row["mona_seconds"] = timings["mona"].median
        row["mona_peak_mib"] = round(max(peaks) / 1024, 1)
    return row


def _timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def run_benchmark(families: list[str], repeats: int = 3, mona: bool = True,
                  timeout: float = 60.0, memory_gib: float = 4.0, say=print) -> dict:
    """Every case of the families; `mona` False (or MONA missing) times ours alone."""
    why = mona_available()
    use_mona = mona and why is None
    rows = []
    load = [os.getloadavg()[0]]
    for family in families:
        for n in SIZES[family]:
            rows.append(_case(family, n, repeats, use_mona, timeout,
                              int(memory_gib * (1 << 30)), say))
    load.append(os.getloadavg()[0])
    return {"repeats": repeats, "mona": use_mona, "mona_missing": why, "load": load,
            "launcher_kib": launcher_kib() if use_mona else None,
            "timeout_s": timeout, "memory_gib": memory_gib, "cases": rows}


def format_report(res: dict) -> str:
    head = ("| family | n | our DFA states | our time (s) | MONA states (ltlf2dfa) | MONA, "
            "non-empty traces | same language | MONA time (s) | MONA peak (MiB) |")
    lines = [f"load average {res['load'][0]:.1f} -> {res['load'][1]:.1f}; medians of "
             f"{res['repeats']} interleaved rounds", "", head,
             "|---|---:|---:|---:|---:|---:|---|---:|---:|"]
    for r in res["cases"]:
        if not res["mona"]:
            mona = ["-"] * 5
        elif r.get("mona_status") != "ok":
            mona = [r.get("mona_status", "-"), "-", "-", f"{r.get('mona_seconds', 0):.3f}",
                    f"{r.get('mona_peak_mib', 0):.1f}"]
        else:
            mona = [f"{r['mona_states']:,}", f"{r['mona_nonempty']:,}",
                    "yes" if r["same_language"] else "NO", f"{r['mona_seconds']:.3f}",
                    f"{r['mona_peak_mib']:.1f}"]
        lines.append(f"| {r['family']} | {r['n']} | {r['states']:,} | {r['seconds']:.3f} | "
                     + " | ".join(mona) + " |")
    if res["mona_missing"]:
        lines.append(f"\nMONA not run: missing {res['mona_missing']}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="cra bench ltlf", description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3, help="interleaved rounds (median)")
    ap.add_argument("--only", default=",".join(SIZES),
                    help=f"comma-separated families: {', '.join(SIZES)}")
    ap.add_argument("--no-mona", action="store_true", help="time our construction alone")
    ap.add_argument("--timeout", type=float, default=60.0,
                    help="seconds one MONA run may take (default 60)")
    ap.add_argument("--memory", type=float, default=4.0,
                    help="GiB of address space one MONA run may use (default 4)")
    ap.add_argument("--json", action="store_true", help="print the JSON result")
    args = ap.parse_args(argv)
    families = [f.strip() for f in args.only.split(",") if f.strip()]
    bad = [f for f in families if f not in SIZES]
    if bad or args.repeats < 1 or not args.timeout > 0 or not args.memory > 0:
        what = (f"--only {bad[0]!r}: use {', '.join(SIZES)}" if bad else
                "--repeats, --timeout and --memory must be positive")
        print(f"error: {what}", file=sys.stderr)
        return 2
    try:
        res = run_benchmark(families, args.repeats, not args.no_mona, args.timeout,
                            args.memory, say=lambda m: print(m, file=sys.stderr)
                            if sys.stderr.isatty() else None)
    except BenchError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(json.dumps(res, indent=2) if args.json else format_report(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
