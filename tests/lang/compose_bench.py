"""Timing of the product construction on two 50-state parts (run by hand, not by pytest):

    PYTHONPATH=. python tests/lang/compose_bench.py [ROUNDS]

Each part is a 50-state chain over `a, b, c, d, e exclusive` with a counter, five rules per
state (advance on its letter with and without the counter, step back on `d`, fail on `c`,
otherwise stay).  Prints medians over ROUNDS (default 5) of: compose (reading and checking
the parts, then the product), the product construction alone (the size report's figure),
`check` of the product and `lower` (the tables).
"""

from __future__ import annotations

import statistics
import sys
import tempfile
import time
from pathlib import Path

from cra_lang.lang.check import check
from cra_lang.lang.compose import compose
from cra_lang.lang.parser import parse_file
from cra_lang.machine.lower import lower


def chain(name: str, letter: str) -> str:
    lines = [f"machine {name}", "horizon 200", "propositions a, b, c, d, e exclusive",
             "counters k", "states " + ", ".join(f"s{i}" for i in range(50)), "start s0",
             "accept done", "reject fail"]
    for i in range(50):
        nxt, back = (f"s{i + 1}" if i < 49 else "done"), f"s{max(i - 1, 0)}"
        lines += [f"s{i} -> {nxt} on {letter} and k == 0 reward 1",
                  f"s{i} -> {nxt} on {letter} and k != 0 do k -= 1",
                  f"s{i} -> {back} on d do k += 1", f"s{i} -> fail on c",
                  f"s{i} -> s{i} otherwise"]
    return "\n".join(lines) + "\n"


def main(rounds: int) -> None:
    d = Path(tempfile.mkdtemp())
    (d / "x.cra").write_text(chain("x", "a"), encoding="utf-8")
    (d / "y.cra").write_text(chain("y", "b"), encoding="utf-8")
    for op in ("and", "or", "then"):
        (d / f"z_{op}.cra").write_text(
            f'import "x.cra" as x\nimport "y.cra" as y\nmachine z = x {op} y\n',
            encoding="utf-8")
    times: dict[str, dict[str, list[float]]] = {op: {} for op in ("and", "or", "then")}
    for _ in range(rounds):  # interleaved: one round of every operator at a time
        for op in times:
            spec, text = parse_file(d / f"z_{op}.cra")
            t0 = time.perf_counter()
            c = compose(spec, text)
            t1 = time.perf_counter()
            assert not [x for x in check(c.spec) if x.severity == "error"]
            t2 = time.perf_counter()
            lower(c.spec)
            t3 = time.perf_counter()
            for key, v in (("compose", t1 - t0), ("product", c.report.seconds),
                           ("check", t2 - t1), ("lower", t3 - t2)):
                times[op].setdefault(key, []).append(v)
            times[op]["size"] = [c.report.states, c.report.transitions]
    for op, t in times.items():
        states, rules = t.pop("size")
        cells = ", ".join(f"{k} {statistics.median(v):.3f} s" for k, v in t.items())
        print(f"x {op} y: {states} states, {rules} transitions; medians of {rounds}: {cells}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
