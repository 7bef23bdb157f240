"""Runs one program and writes its peak RSS: `python -S mona_launcher.py LIMIT REPORT PROG ARGS`.

A child's `ru_maxrss` counts the address space it was spawned from, so MONA spawned from the
benchmark's own process would be charged that process's size; run by path from a bare
interpreter (`-S`: no site, imports only the standard library), this launcher adds about 9 MB
(`cra bench ltlf` measures and reports it).  LIMIT is the address-space limit in bytes; the
program's standard error goes to its standard output; REPORT gets "maxrss_kib wait_status
seconds" (the program's own wall time, the launcher's start-up left out).
"""

import os
import resource
import sys
import time


def main() -> None:
    limit, report, program = int(sys.argv[1]), sys.argv[2], sys.argv[3]
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    t0 = time.perf_counter()
    pid = os.posix_spawnp(program, [program, *sys.argv[4:]], os.environ,
                          file_actions=[(os.POSIX_SPAWN_DUP2, 1, 2)])
    _, status, usage = os.wait4(pid, 0)
    seconds = time.perf_counter() - t0
    with open(report, "w", encoding="utf-8") as f:
        f.write(f"{usage.ru_maxrss} {status} {seconds!r}")


if __name__ == "__main__":
    main()
