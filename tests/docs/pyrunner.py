"""Runs a page's Python blocks in one namespace, in order, for `test_examples.py`.

Reads one block file per line on stdin; runs it with `runpy.run_path`, the namespace carried
from block to block (a page's later blocks use its earlier names, as a reader's session
would); answers on the file descriptor given as the first argument: `ok`, or `error` and the
traceback as one JSON string.  The blocks' own output goes to stdout/stderr.
"""

from __future__ import annotations

import json
import os
import runpy
import sys
import traceback


def main() -> None:
    answers = os.fdopen(int(sys.argv[1]), "w", buffering=1)
    sys.path.insert(0, os.getcwd())  # modules beside the examples, as `python file.py` finds
    namespace: dict = {}
    for line in sys.stdin:
        path = line.strip()
        try:
            namespace = runpy.run_path(path, init_globals=namespace, run_name="__main__")
            sys.stdout.flush()
            sys.stderr.flush()
            answers.write("ok\n")
        except BaseException:  # a block's failure, whatever it is (SystemExit too), is reported
            sys.stdout.flush()
            sys.stderr.flush()
            answers.write("error " + json.dumps(traceback.format_exc()) + "\n")


if __name__ == "__main__":
    main()
