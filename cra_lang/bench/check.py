"""Check-time scaling: `cra check` wall time on generated specs that stress the checker.

Three families, each the shape that broke an earlier checker (issue 10, items 3-4):

* chain N: N states in a line, two rules each (a quadratic membership test made 16k states
  take 114 s);
* props x counters P x K: P non-exclusive propositions and K counters, every state mixing
  propositions and zero tests (dense enumeration of Σ × {0,1}^k needed 2^(P+K) cells per guard);
* disjuncts D: a reward machine with one D-disjunct formula, imported with `cra import-rm`.

The first figure is the median wall time of `python -m cra_lang.cli check FILE` in a subprocess
(start-up and parsing included), over `--repeat` runs, the second its CPU time (what load
distorts least); the next two split it in-process into parsing and `check()` (the static checks
alone).  The load average is printed before and after.  `main(argv)` prints a Markdown table.

Start-up is measured as a user meets it: a `pip install` compiles every module to bytecode,
while a checkout on a machine with PYTHONDONTWRITEBYTECODE=1 (these machines) recompiles
the package in every process (the 7,800-line parse tables alone cost 0.13-0.17 s).  So the
subprocesses run with PYTHONPYCACHEPREFIX pointing at a private folder that one untimed run
fills (`--bytecode compiled`, the default); `--bytecode none` times the recompiling checkout.
"""

from __future__ import annotations

import argparse
import os
import random
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CHAINS = (2000, 4000, 8000, 16000, 20000)
GRID = ((4, 4), (8, 8), (16, 2), (12, 12), (16, 16))
DISJUNCTS = (300, 1000, 3000)
LETTERS = "abcdefghijklmnop"


def chain_spec(n: int) -> str:
    """N states s0..s{N-1}; `A` moves on, anything else stays; the last one accepts."""
    lines = ["machine chain", "horizon 100", "propositions A, B exclusive",
             "states " + ", ".join(f"s{i}" for i in range(n)), "start s0", "accept done"]
    for i in range(n):
        nxt = f"s{i + 1}" if i + 1 < n else "done"
        lines += [f"s{i} -> {nxt} on A", f"s{i} -> s{i} otherwise"]
    return "\n".join(lines) + "\n"


def grid_spec(p: int, k: int) -> str:
    """P non-exclusive propositions, K counters: state i counts p_i, spends c_i, moves on."""
    props = [f"p{j}" for j in range(p)]
    counters = [f"c{j}" for j in range(k)]
    n = max(k, 1)
    lines = ["machine grid", "horizon 100", "propositions " + ", ".join(props)]
    if counters:
        lines.append("counters " + ", ".join(counters))
    lines += ["states " + ", ".join(f"s{i}" for i in range(n)), "start s0", "accept done"]
    for i in range(n):
        nxt = f"s{i + 1}" if i + 1 < n else "done"
        a, b = props[i % p], props[(i + 1) % p]
        trig = f"({a} or {b})"
        if counters:
            c = counters[i]
            lines += [f"s{i} -> s{i} on {trig} and {c} != 0 do {c} -= 1",
                      f"s{i} -> {nxt} on {trig} and {c} == 0 reward 1",
                      f"s{i} -> s{i} on not {trig} do {c} += 1"]
        else:
            lines += [f"s{i} -> {nxt} on {trig} reward 1", f"s{i} -> s{i} on not {trig}"]
    return "\n".join(lines) + "\n"


def rm_text(disjuncts: int, seed: int = 0) -> str:
    """A reward_machines file whose first transition has `disjuncts` distinct DNF disjuncts."""
    rng = random.Random(seed)
    terms: set[str] = set()
    while len(terms) < disjuncts:
        letters = rng.sample(LETTERS, rng.randint(3, 6))
        terms.add("&".join(x if rng.random() < 0.6 else f"!{x}" for x in sorted(letters)))
    formula = "|".join(sorted(terms))
    return (f"0 # initial state\n[2] # terminal state\n"
            f"(0,1,'{formula}',ConstantRewardFunction(0))\n"
            f"(0,0,'!a',ConstantRewardFunction(0))\n"
            f"(1,2,'p',ConstantRewardFunction(1))\n"
            f"(1,1,'!p',ConstantRewardFunction(0))\n")


def _cli(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cra_lang.cli", *args], capture_output=True,
                          text=True, check=False, env=env)


def bytecode_env(mode: str, cache: Path) -> dict[str, str]:
    """The environment of the timed runs: `compiled` reads bytecode from `cache` (filled now
    by one untimed `cra check`), `none` forbids bytecode, so every module is compiled anew."""
    env = dict(os.environ)
    if mode == "none":
        env["PYTHONDONTWRITEBYTECODE"] = "1"
        env.pop("PYTHONPYCACHEPREFIX", None)
        return env
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    env["PYTHONPYCACHEPREFIX"] = str(cache)
    base = Path(__file__).resolve().parents[2] / "specs" / "letterworld" / "anbcn.cra"
    warm = [sys.executable, "-m", "cra_lang.cli", "check", str(base)] if base.is_file() \
        else [sys.executable, "-m", "cra_lang.cli", "--version"]
    subprocess.run(warm, capture_output=True, env=env, check=False)
    return env


def _children_cpu() -> float:
    use = resource.getrusage(resource.RUSAGE_CHILDREN)
    return use.ru_utime + use.ru_stime


def time_check(path: Path, repeat: int,
               env: dict[str, str] | None = None) -> tuple[float, float, str]:
    """Median wall and CPU seconds of `cra check PATH` and the first line of its verdict.

    CPU (user + system of the child) is what a loaded shared machine distorts least."""
    times, cpu, verdict = [], [], ""
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), _children_cpu()
        res = _cli("check", str(path), env=env)
        times.append(time.perf_counter() - t0)
        cpu.append(_children_cpu() - c0)
        text = (res.stdout + res.stderr).strip().splitlines()
        verdict = f"exit {res.returncode}: " + (text[0] if text else "")
    return statistics.median(times), statistics.median(cpu), verdict


def time_in_process(path: Path, repeat: int) -> tuple[float, float]:
    """Median seconds of parsing and of `check` alone, in this process (no start-up)."""
    from cra_lang.lang.check import check
    from cra_lang.lang.parser import parse

    text = path.read_text(encoding="utf-8")
    parse_t, check_t = [], []
    for _ in range(repeat):
        t0 = time.perf_counter()
        spec = parse(text, path.name)
        t1 = time.perf_counter()
        check(spec)
        parse_t.append(t1 - t0)
        check_t.append(time.perf_counter() - t1)
    return statistics.median(parse_t), statistics.median(check_t)


def _cases(tmp: Path, families: set[str], env: dict[str, str]) -> list[tuple[str, Path]]:
    base = Path(__file__).resolve().parents[2] / "specs" / "letterworld" / "anbcn.cra"
    # start-up and a small spec, for scale (present in a source checkout)
    out: list[tuple[str, Path]] = [("baseline: specs/letterworld/anbcn.cra", base)
                                   ] if base.is_file() else []
    if "chain" in families:
        for n in CHAINS:
            p = tmp / f"chain{n}.cra"
            p.write_text(chain_spec(n), encoding="utf-8")
            out.append((f"chain {n:,} states", p))
    if "grid" in families:
        for pp, k in GRID:
            p = tmp / f"grid{pp}x{k}.cra"
            p.write_text(grid_spec(pp, k), encoding="utf-8")
            out.append((f"{pp} propositions x {k} counters", p))
    if "disjuncts" in families:
        for d in DISJUNCTS:
            rm, p = tmp / f"rm{d}.txt", tmp / f"rm{d}.cra"
            rm.write_text(rm_text(d), encoding="utf-8")
            res = _cli("import-rm", str(rm), "-o", str(p), env=env)
            if res.returncode != 0:
                print(f"import-rm of {d} disjuncts failed: {res.stderr.strip()[:300]}",
                      file=sys.stderr)
                continue
            out.append((f"imported RM, {d:,} disjuncts", p))
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="cra bench check", description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per case (median reported)")
    ap.add_argument("--only", default="chain,grid,disjuncts",
                    help="comma-separated families: chain, grid, disjuncts")
    ap.add_argument("--bytecode", choices=["compiled", "none"], default="compiled",
                    help="compiled (default): modules read from bytecode, as after a pip "
                         "install; none: recompiled by every process")
    args = ap.parse_args(argv)
    if args.repeat < 1:
        print("error: --repeat must be at least 1", file=sys.stderr)
        return 2
    families = {f.strip() for f in args.only.split(",") if f.strip()}
    if not families <= {"chain", "grid", "disjuncts"}:
        print(f"error: --only {args.only!r}: use chain, grid, disjuncts", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as d:
        env = bytecode_env(args.bytecode, Path(d) / "pycache")
        cases = _cases(Path(d), families, env)
        print(f"load average {os.getloadavg()[0]:.1f}; bytecode: {args.bytecode}")
        print(f"| spec | `cra check`, median of {args.repeat} (s) | its CPU (s) | parse (s) "
              f"| `check()` (s) | verdict |")
        print("|---|---:|---:|---:|---:|---|")
        for name, path in cases:
            secs, cpu, verdict = time_check(path, args.repeat, env)
            try:
                parse_s, check_s = (f"{x:.2f}" for x in time_in_process(path, args.repeat))
            except RecursionError:
                parse_s, check_s = "RecursionError", "-"
            verdict = verdict.replace(str(path), path.name).replace("|", "\\|")
            print(f"| {name} | {secs:.2f} | {cpu:.2f} | {parse_s} | {check_s} | {verdict[:120]} |",
                  flush=True)
        print(f"load average {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
