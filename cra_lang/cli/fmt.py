"""`cra fmt FILE...`: rewrite specs in canonical form (`cra_lang.lang.fmt`), in place.

A folder stands for the `.cra` files under it; `-` reads standard input and writes the result
to standard output.  A file that does not parse is reported (`file:line:col: error: ...`) and
left untouched; a formatted file replaces the old one atomically (a temporary file beside it,
then a rename), so an error or an interrupt never leaves half a file.  `--check` writes nothing:
it prints a unified diff for each file that is not formatted and exits 1.
"""

from __future__ import annotations

import argparse
import contextlib
import difflib
import os
import sys
import tempfile
from collections.abc import Iterator
from pathlib import Path

from cra_lang.lang.diagnostics import CraError, Diagnostic, Location

HELP = "format specs in canonical form (in place; --check only reports)"
STDIN = "-"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("files", nargs="+", metavar="FILE",
                   help="spec files or folders (their .cra files); '-' for standard input")
    p.add_argument("--check", action="store_true",
                   help="write nothing; print a diff and exit 1 if a file is not formatted")


def spec_files(paths: list[str]) -> Iterator[str]:
    """The files named, a folder replaced by its `.cra` files (sorted, recursively)."""
    for path in paths:
        if path != STDIN and Path(path).is_dir():
            yield from (str(p) for p in sorted(Path(path).rglob("*.cra")) if p.is_file())
        else:
            yield path


def write_atomically(path: str, text: str) -> None:
    """Replace the file's content with `text` by writing a temporary file beside it and renaming
    it over the file (the target of a link is replaced, and its permission bits are kept)."""
    target = os.path.realpath(path)
    folder, name = os.path.split(target)
    mode = os.stat(target).st_mode & 0o7777
    fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".tmp", dir=folder)
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def diff(old: str, new: str, name: str) -> str:
    """A unified diff from `old` to `new`, headed `a/NAME` and `b/NAME`."""
    lines = difflib.unified_diff(old.splitlines(keepends=True), new.splitlines(keepends=True),
                                 f"a/{name.lstrip('/')}", f"b/{name.lstrip('/')}")
    return "".join(x if x.endswith("\n") else x + "\n\\ No newline at end of file\n"
                   for x in lines)


def _read(path: str) -> str:
    from cra_lang.lang.parser import read_spec

    if path != STDIN:
        return read_spec(path)
    try:
        return sys.stdin.buffer.read().decode("utf-8")
    except UnicodeDecodeError as err:
        raise CraError([Diagnostic("error", "standard input is not valid UTF-8 text",
                                   Location("<stdin>", 1, 1), code="io")]) from err


def _one(path: str, check: bool) -> tuple[bool, bool]:
    """(ok, changed) for one file, after reporting it; errors are printed, never raised."""
    from cra_lang.lang.fmt import format_text

    name = "<stdin>" if path == STDIN else path
    try:
        text = _read(path)
        new = format_text(text, name)
    except CraError as err:
        print(err.render(), file=sys.stderr)
        return False, False
    changed = new != text
    if check:
        if changed:
            sys.stdout.write(diff(text, new, name))
        return not changed, changed
    if path == STDIN:
        sys.stdout.write(new)
    elif changed:
        try:
            write_atomically(path, new)
        except OSError as err:
            print(f"{path}:1:1: error: cannot write the formatted spec: {err.strerror}",
                  file=sys.stderr)
            return False, False
        print(f"reformatted {path}", file=sys.stderr)
    return True, changed


def run(args: argparse.Namespace) -> int:
    ok = True
    total = changed = 0
    for path in spec_files(args.files):
        good, was_changed = _one(path, args.check)
        ok = ok and good
        total += 1
        changed += was_changed
    if args.check and changed:
        print(f"{changed} of {total} file(s) not formatted (run `cra fmt` on them)",
              file=sys.stderr)
    return 0 if ok else 1
