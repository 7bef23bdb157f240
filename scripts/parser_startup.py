"""Start-up of `cra check specs/letterworld/anbcn.cra` with four ways of getting the LALR tables.

    python scripts/parser_startup.py [--runs 7]

(a) no cache: Lark builds the tables in memory in every process;
(b) Lark's pickle cache, only in a directory owned by the user with mode 0700 (checked);
(c) Lark's own serialisation shipped in `cra_lang/lang/cra_tables.py` (`TABLES`), read by
    `Lark.load` from a dict (no pickle): the default until the parser stopped importing Lark;
(d) what ships: the driver's tables (`cra_tables.FAST`, plain data read by `lalr.py`): no
    pickle, nothing outside the package, and Lark not imported unless a spec has a syntax error.
(a)-(c) read the driver's tables off the Lark parser they get (`lalr.tables_from_lark`).
Each is a fresh `python -c` process (interpreter start included), with modules loaded from
bytecode as after `pip install` (`--no-bytecode`: compiled from source each time); runs are
interleaved and the median wall and CPU times are printed.  Figures go to docs/reliability.md.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
SPEC = "specs/letterworld/anbcn.cra"
RUN = f"sys.exit(main(['check', {SPEC!r}]))"
PATCH = ("import functools, os, stat; from lark import Lark; import cra_lang.lang.parser as P\n"
         "from cra_lang.lang import lalr\n"
         "def build(name='cra.lark', cache=False):\n"
         "    return Lark(P.grammar_text(name), cache=cache, **P.OPTIONS)\n"
         "def tables(parser):\n"
         "    return lalr.Tables(lalr.tables_from_lark(parser))\n")
SAFE_DIR = ("def safe(d):\n"
            "    st = os.lstat(d)\n"
            "    ok = (stat.S_ISDIR(st.st_mode) and st.st_uid == os.geteuid()\n"
            "          and st.st_mode & 0o077 == 0)\n"
            "    return os.path.join(d, 'cra.lark-cache') if ok else False\n")


def variants(cache_dir: str) -> dict[str, str]:
    head = "import sys\nfrom cra_lang.cli.main import main\n"
    return {
        "a: no cache (build in memory)": head + PATCH
        + "P.fast_tables = functools.cache(lambda name='cra.lark': tables(build(name)))\n" + RUN,
        "b: pickle cache in a checked 0700 dir": head + PATCH + SAFE_DIR
        + f"P.fast_tables = functools.cache(lambda name='cra.lark': tables(build(name, "
          f"safe({cache_dir!r}))))\n" + RUN,
        "c: shipped Lark tables (Lark.load)": head + PATCH
        + "P.fast_tables = functools.cache(lambda name='cra.lark': tables(P.lark_parser()))\n"
        + RUN,
        "d: shipped driver tables (no Lark)": head + RUN,
    }


ENV: dict[str, str] = {}


def once(code: str) -> tuple[float, float]:
    """(wall, CPU) seconds of one process; CPU (user + system) is what a loaded machine
    distorts least."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True, capture_output=True,
                   env={**os.environ, "PYTHONPATH": str(ROOT), **ENV})
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--no-bytecode", action="store_true",
                    help="compile every module from source each run (PYTHONDONTWRITEBYTECODE)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as cache_dir, tempfile.TemporaryDirectory() as pyc:
        # as after `pip install`: modules load from .pyc (kept in a private prefix, not the tree)
        os.environ.pop("PYTHONDONTWRITEBYTECODE", None)
        ENV.update({"PYTHONDONTWRITEBYTECODE": "1"} if args.no_bytecode
                   else {"PYTHONPYCACHEPREFIX": pyc})
        codes = variants(cache_dir)
        for code in codes.values():  # warm the OS caches, the .pyc files and variant b's cache
            once(code)
        codes = {"python -c pass": "pass", **codes}
        times: dict[str, list[tuple[float, float]]] = {k: [] for k in codes}
        for _ in range(args.runs):
            for name, code in codes.items():
                times[name].append(once(code))
    print(f"median of {args.runs} runs: wall s / CPU s")
    for name, ts in times.items():
        wall = statistics.median(t[0] for t in ts)
        cpu = statistics.median(t[1] for t in ts)
        print(f"  {name:<40} {wall:.3f} / {cpu:.3f}")


if __name__ == "__main__":
    main()
