"""True optimal episode lengths of the OfficeWorld tasks by BFS over (cell, configuration).

Used to judge whether greedy policies are optimal, not merely successful.  Usage:
    .venv/bin/python scripts/experiments/officeworld_optimal.py SPEC [SPEC ...] [--mail M]
"""

from __future__ import annotations

import argparse
import json
from collections import deque

from cra_lang.api import load_machine
from cra_lang.envs.officeworld import MAIL_CELL, OBJECTS, START, move
from cra_lang.rl.labels import LabelReader


def optimal_length(spec: str, mail: int | None = None) -> int | None:
    """Fewest steps from the start to an accepting configuration (None if impossible)."""
    m = load_machine(spec)
    labels = LabelReader(m)
    u0, c0 = m.initial()
    start = (START, mail, u0, c0)
    seen = {start}
    queue = deque([(start, 0)])
    while queue:
        (cell, left, u, c), d = queue.popleft()
        for action in range(4):
            nxt = move(cell, action)
            props: frozenset[str] = frozenset()
            new_left = left
            if mail is None:  # OfficeWorld: labels hold while standing on a cell
                obj = OBJECTS.get(nxt)
                props = frozenset({obj}) if obj else frozenset()
            elif nxt != cell:  # OfficeWorldMail: labels on arrival only
                if nxt == MAIL_CELL:
                    props = frozenset({"e"}) if left else frozenset({"x"})
                    new_left = max(left - 1, 0)
                elif nxt in OBJECTS:
                    props = frozenset({OBJECTS[nxt]})
            nu, nc, _ = m.step(u, c, labels(props))
            if m.accepting[nu]:
                return d + 1
            key = (nxt, new_left, nu, nc)
            if not m.terminal[nu] and key not in seen:
                seen.add(key)
                queue.append((key, d + 1))
    return None


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("specs", nargs="+")
    ap.add_argument("--mail", type=int, action="append", default=None)
    args = ap.parse_args()
    out = {}
    for spec in args.specs:
        if args.mail:
            out[spec] = {str(k): optimal_length(spec, k) for k in args.mail}
        else:
            out[spec] = optimal_length(spec)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
