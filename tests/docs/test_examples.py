"""Every fenced example in README.md and docs/*.md runs, and says what it said when written.

The convention (docs/design.md, "Examples in the docs are tests"; the parser: `markdown.py`):
``python`` blocks of a page run in order in one namespace; ``console`` blocks run their ``$ ``
commands and compare the output (``...`` matches anything); ``bash``/``sh`` blocks must exit 0;
``cra`` blocks must pass `cra check`; ``text`` and data formats are not run.  Each page runs in
a scratch directory holding copies of `specs/`, `examples/` and `scripts/`, with `cra` and
`python` on PATH (this checkout's code) and every `cra train` given smoke budgets
(`SMOKE_TRAIN_FLAGS`, appended, so they win; a page may set others for a block with
``<!-- doc-test: train-flags ... -->``; ``<!-- doc-test: cwd DIR -->`` runs a shell block in
DIR of the scratch directory).  Blocks marked ``<!-- doc-test: slow -->`` run only in
a page's slow test (`pytest -m slow`); ``<!-- doc-test: skip REASON -->`` never.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from tests.docs.markdown import Block, PageError, blocks, commands, output_matches

ROOT = Path(__file__).resolve().parents[2]
PAGES = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
COPIED = ("specs", "examples", "scripts")
SMOKE_TRAIN_FLAGS = ("--steps 600 --seeds 2 --eval-every 300 --eval-episodes 2 --workers 1 "
                     "--quiet")
BLOCK_TIMEOUT_S = 900
SHIM = """#!/usr/bin/env bash
# `cra` for the docs' examples: this checkout's code; smoke budgets for every `cra train`
if [ "${1:-}" = train ] && [ -n "${CRA_DOCS_TRAIN_FLAGS:-}" ]; then
  # shellcheck disable=SC2086  # the flags are words
  exec "%(python)s" -m cra_lang.cli "$@" $CRA_DOCS_TRAIN_FLAGS
fi
exec "%(python)s" -m cra_lang.cli "$@"
"""


def _page_blocks(page: Path) -> list[Block]:
    return blocks(page, str(page.relative_to(ROOT)))


# pages whose quick blocks still take >= 10 s on two loaded cores: their whole test is slow, so
# `pytest -m "not slow"` stays the quick loop (the full suite runs them)
SLOW_PAGES = {"docs/own_environment.md", "docs/first_task.md", "docs/language.md"}


def _cases() -> list:
    cases = []
    for page in PAGES:
        rel = str(page.relative_to(ROOT))
        try:
            found = _page_blocks(page)
        except PageError:  # reported by test_every_fence_says_what_it_holds
            found = []
        cases.append(pytest.param(page, False, id=rel,
                                  marks=[pytest.mark.slow] if rel in SLOW_PAGES else []))
        if any(b.slow and b.executed for b in found):
            cases.append(pytest.param(page, True, id=f"{rel}[slow]", marks=pytest.mark.slow))
    return cases


class Scratch:
    """A page's working directory and environment: copies of the example trees, `cra` and
    `python` on PATH, one Python process for the page's Python blocks."""

    def __init__(self, root: Path) -> None:
        self.dir = root / "work"
        self.dir.mkdir()
        for name in COPIED:
            shutil.copytree(ROOT / name, self.dir / name, symlinks=True,
                            ignore=shutil.ignore_patterns("__pycache__", "runs"))
        bin_dir = root / "bin"
        bin_dir.mkdir()
        (bin_dir / "cra").write_text(SHIM % {"python": sys.executable})
        (bin_dir / "cra").chmod(0o755)
        (bin_dir / "python").symlink_to(sys.executable)
        self.env = {**os.environ, "PATH": f"{bin_dir}{os.pathsep}{os.environ['PATH']}",
                    "PYTHONPATH": str(ROOT), "PYTHONUNBUFFERED": "1", "MPLBACKEND": "Agg",
                    "CRA_DOCS_TRAIN_FLAGS": SMOKE_TRAIN_FLAGS, "COLUMNS": "100",
                    "PYTHONDONTWRITEBYTECODE": "1"}
        self.env.pop("CRA_DEBUG", None)
        self.log = root / "python-blocks.log"
        self._python: subprocess.Popen | None = None
        self._answers = None
        self._count = 0

    def close(self) -> None:
        if self._python is not None:
            self._python.stdin.close()
            self._python.wait(timeout=60)

    def _env_for(self, block: Block) -> dict[str, str]:
        flags = block.directives.get("train-flags")
        return self.env if flags is None else {**self.env, "CRA_DOCS_TRAIN_FLAGS": flags}

    # ------------------------------------------------------------------ kinds
    def run(self, block: Block) -> None:
        {"python": self.python, "console": self.console, "bash": self.shell, "sh": self.shell,
         "shell": self.shell, "cra": self.spec, "synopsis": synopsis}[block.lang](block)

    def python(self, block: Block) -> None:
        if self._python is None:
            read, write = os.pipe()
            with open(self.log, "w") as log:
                self._python = subprocess.Popen(
                    [sys.executable, str(Path(__file__).with_name("pyrunner.py")), str(write)],
                    cwd=self.dir, env=self.env, stdin=subprocess.PIPE, stdout=log,
                    stderr=subprocess.STDOUT, text=True, pass_fds=(write,))
            os.close(write)
            self._answers = os.fdopen(read)
        self._count += 1
        path = self.dir.parent / f"block_{self._count}_line_{block.line}.py"
        path.write_text(block.body, encoding="utf-8")
        self._python.stdin.write(f"{path}\n")
        self._python.stdin.flush()
        answer = self._answers.readline()
        if not answer:
            pytest.fail(f"{block.where}: the Python process died:\n{self._tail()}")
        if answer.startswith("error "):
            pytest.fail(f"{block.where}: the Python block failed:\n{json.loads(answer[6:])}\n"
                        f"its output:\n{self._tail()}")

    def _tail(self, n: int = 3000) -> str:
        return self.log.read_text(errors="replace")[-n:]

    def console(self, block: Block) -> None:
        cmds = commands(block)
        script = "".join(f"{{ {c.text}\n}} 2>&1\nprintf '@@DOC-RC %d@@\\n' $?\n" for c in cmds)
        out = self._bash(block, script)
        parts = re.split(r"@@DOC-RC (\d+)@@\n", out)
        for k, c in enumerate(cmds):
            if 2 * k + 1 >= len(parts):
                pytest.fail(f"{block.where}: `{c.text}` did not finish:\n{out[-3000:]}")
            got, code = parts[2 * k], int(parts[2 * k + 1])
            where = f"{block.page}:{c.line}"
            if code != c.exit_code:
                pytest.fail(f"{where}: `{c.text}` exited {code}, the page says "
                            f"{c.exit_code}; its output:\n{got[-3000:]}")
            if c.expected and not output_matches(c.expected, got):
                pytest.fail(f"{where}: `{c.text}` printed\n{got[-3000:]}\nbut the page shows\n"
                            + "\n".join(c.expected))

    def shell(self, block: Block) -> None:
        out = self._bash(block, f"set -euo pipefail\n{block.body}\nprintf '@@DOC-RC 0@@\\n'\n")
        if not out.endswith("@@DOC-RC 0@@\n"):
            pytest.fail(f"{block.where}: the script failed; its output:\n{out[-3000:]}")

    def spec(self, block: Block) -> None:
        path = self.dir / f"_doc_spec_line_{block.line}.cra"
        path.write_text(block.body, encoding="utf-8")
        done = subprocess.run(["cra", "check", str(path)], cwd=self.dir, env=self.env,
                              capture_output=True, text=True, timeout=120)
        if done.returncode:
            pytest.fail(f"{block.where}: the spec does not pass `cra check`:\n{done.stderr}")

    def _bash(self, block: Block, script: str) -> str:
        try:
            cwd = self.dir / block.directives.get("cwd", ".")
            done = subprocess.run(["bash", "-o", "pipefail", "-c", script], cwd=cwd,
                                  env=self._env_for(block), stdout=subprocess.PIPE,
                                  stderr=subprocess.STDOUT, text=True, timeout=BLOCK_TIMEOUT_S)
        except subprocess.TimeoutExpired as err:
            pytest.fail(f"{block.where}: still running after {BLOCK_TIMEOUT_S} s (mark it "
                        f"`<!-- doc-test: slow -->`, or give it a smaller budget):\n"
                        f"{(err.stdout or '')[-2000:]}")
        return done.stdout


def _options(command: str) -> set[str] | None:
    """The option strings of `cra COMMAND` (None: no such command)."""
    import argparse

    from cra_lang.cli.main import COMMANDS, build_parser

    name = command.replace("-", "_")
    if name not in COMMANDS:
        return None
    parser = build_parser(name)
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    found: set[str] = set()
    stack = [sub.choices[command]]
    while stack:  # a command's own subcommands (cra bench machine ...) count as its flags too
        p = stack.pop()
        found |= set(p._option_string_actions)
        stack += [c for a in p._actions if isinstance(a, argparse._SubParsersAction)
                  for c in a.choices.values()]
    return found


def synopsis(block: Block) -> None:
    """Each `cra COMMAND ...` line names a command that exists, with flags it takes (a
    synopsis shows alternatives and placeholders, so it is read, not run)."""
    entries: list[tuple[int, str]] = []
    for k, line in enumerate(block.body.splitlines()):
        text = line.split(" #", 1)[0] if not line.lstrip().startswith("#") else ""
        if text.startswith("cra "):
            entries.append((block.line + 1 + k, text))
        elif text.startswith((" ", "\t")) and entries and text.strip():
            entries[-1] = (entries[-1][0], entries[-1][1] + " " + text.strip())
    if not entries:
        pytest.fail(f"{block.where}: a synopsis block names no `cra COMMAND`")
    for line, text in entries:
        words = text.split()
        options = _options(words[1])
        if options is None:
            pytest.fail(f"{block.page}:{line}: `cra {words[1]}` is no command")
        own = words[2:words.index("--")] if "--" in words else words[2:]
        for flag in re.findall(r"(?<![\w-])--[a-z][a-z0-9-]*", " ".join(own)):
            if flag not in options:
                pytest.fail(f"{block.page}:{line}: `cra {words[1]}` takes no {flag}")


@pytest.mark.parametrize("page, slow", _cases())
def test_page_examples_run(page: Path, slow: bool, tmp_path: Path) -> None:
    found = _page_blocks(page)
    todo = [b for b in found if b.executed and (slow or not b.slow)]
    if not todo:
        pytest.skip("no executed examples")
    scratch = Scratch(tmp_path)
    try:
        for block in todo:
            scratch.run(block)
    finally:
        scratch.close()


def test_every_fence_says_what_it_holds() -> None:
    errors = []
    for page in PAGES:
        try:
            _page_blocks(page)
        except PageError as err:
            errors.append(str(err))
    assert not errors, "\n".join(errors)
