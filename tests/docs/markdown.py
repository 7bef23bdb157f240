"""The fenced blocks of a Markdown page, and what each one promises (docs/design.md, "Examples
in the docs are tests").

Every fence must say what it holds.  Executed: ``python`` (the page's Python blocks run in order
in one namespace), ``console`` (``$ `` commands with their expected output), ``bash``/``sh``/
``shell`` (a script that must exit 0), ``cra`` (a whole spec that must pass `cra check`) and
``synopsis`` (lines `cra COMMAND ...`: each command exists and takes every `--flag` written).
Inert: ``text`` and the data formats in `INERT`.  A directive in an HTML comment on the lines
just before a fence changes how it runs: ``<!-- doc-test: skip REASON -->``,
``<!-- doc-test: slow -->``, ``<!-- doc-test: train-flags FLAGS -->`` and, for shell blocks,
``<!-- doc-test: cwd DIR -->`` (the folder the page says its commands run in).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

EXECUTED = ("python", "console", "bash", "sh", "shell", "cra", "synopsis")
INERT = ("text", "json", "lark", "diff", "toml", "yaml", "dot", "csv", "markdown", "html",
         "javascript", "ini", "xml", "jsonc", "lua", "vim", "elisp", "lisp")
FENCE = re.compile(r"^(?P<indent>[ \t]*)(?P<fence>`{3,}|~{3,})(?P<info>[^`]*)$")
DIRECTIVE = re.compile(r"^\s*<!--\s*doc-test:\s*(?P<what>[a-z-]+)\s*(?P<arg>.*?)\s*-->\s*$")
DIRECTIVES = ("skip", "slow", "train-flags", "cwd")


class PageError(ValueError):
    """A page breaks the convention (a fence without a kind, a bad directive): one line."""


@dataclass(frozen=True)
class Block:
    """One fenced block: where it starts, its kind, its text and its directives."""

    page: str
    line: int  # the fence's line (1-based)
    lang: str
    body: str
    directives: dict[str, str] = field(default_factory=dict)

    @property
    def where(self) -> str:
        return f"{self.page}:{self.line}"

    @property
    def executed(self) -> bool:
        return self.lang in EXECUTED and "skip" not in self.directives

    @property
    def slow(self) -> bool:
        return "slow" in self.directives


def blocks(path: Path, name: str | None = None) -> list[Block]:
    """The fenced blocks of a page (PageError on a fence without a known kind)."""
    name = name or str(path)
    lines = path.read_text(encoding="utf-8").splitlines()
    out: list[Block] = []
    problems: list[str] = []
    i = 0
    while i < len(lines):
        m = FENCE.match(lines[i])
        if m is None:
            i += 1
            continue
        fence, indent = m["fence"], len(m["indent"])
        lang = m["info"].strip().split(" ")[0] if m["info"].strip() else ""
        j = i + 1
        close = re.compile(rf"^[ \t]*{re.escape(fence[0])}{{{len(fence)},}}[ \t]*$")
        while j < len(lines) and not close.match(lines[j]):
            j += 1
        if j == len(lines):
            problems.append(f"{name}:{i + 1}: the fence is never closed")
            break
        if lang not in EXECUTED + INERT:
            problems.append(f"{name}:{i + 1}: a fence must say what it holds (one of "
                            f"{', '.join(EXECUTED)} to run it, or {', '.join(INERT[:3])}, ... "
                            f"for what is not run); got {lang or 'nothing'!r}")
        body = "\n".join(line[indent:] if line[:indent].strip() == "" else line
                         for line in lines[i + 1:j])
        try:
            out.append(Block(name, i + 1, lang, body + "\n", _directives(lines, i, name)))
        except PageError as err:
            problems.append(str(err))
        i = j + 1
    if problems:
        raise PageError("\n".join(problems))
    return out


def _directives(lines: list[str], fence: int, name: str) -> dict[str, str]:
    """The doc-test comments on the lines right above line index `fence`."""
    found: dict[str, str] = {}
    k = fence - 1
    while k >= 0 and (m := DIRECTIVE.match(lines[k])):
        if m["what"] not in DIRECTIVES:
            raise PageError(f"{name}:{k + 1}: unknown doc-test directive {m['what']!r} "
                            f"({', '.join(DIRECTIVES)})")
        if m["what"] in ("skip", "cwd", "train-flags") and not m["arg"]:
            raise PageError(f"{name}:{k + 1}: doc-test: {m['what']} needs an argument")
        found[m["what"]] = m["arg"]
        k -= 1
    return found


# ---------------------------------------------------------------------------- console blocks
@dataclass(frozen=True)
class Command:
    """One `$ ` command of a console block and the output it promises."""

    line: int  # within the page
    text: str  # the command, continuation lines joined as the shell would read them
    expected: list[str]  # empty: output not compared
    exit_code: int = 0


def commands(block: Block) -> list[Command]:
    """The commands of a console block: `$ ` lines, `\\`-continued; the lines that follow up
    to the next `$ ` are the expected output; a last line `[exit N]` is the exit status."""
    lines = block.body.rstrip("\n").split("\n")
    out: list[Command] = []
    i = 0
    while i < len(lines):
        if not lines[i].startswith("$ "):
            if lines[i].strip():
                raise PageError(f"{block.page}:{block.line + 1 + i}: a console block starts "
                                f"with a `$ ` command")
            i += 1
            continue
        start, parts = i, [lines[i][2:]]
        while parts[-1].endswith("\\") and i + 1 < len(lines):
            i += 1
            parts.append(lines[i])
        i += 1
        expected: list[str] = []
        while i < len(lines) and not lines[i].startswith("$ "):
            expected.append(lines[i])
            i += 1
        while expected and not expected[-1].strip():
            expected.pop()
        code = 0
        if expected and (m := re.fullmatch(r"\[exit (\d+)\]", expected[-1].strip())):
            code = int(m[1])
            expected.pop()
        out.append(Command(block.line + 1 + start, "\n".join(parts), expected, code))
    return out


def output_matches(expected: list[str], actual: str) -> bool:
    """Whether `actual` (trailing spaces ignored) is `expected`: a line `...` stands for any
    number of lines, `...` inside a line for any text within it."""
    pattern = []
    for line in expected:
        if line.strip() == "...":
            pattern.append(r"(?:[^\n]*\n)*?")
        else:
            parts = [re.escape(p) for p in line.rstrip().split("...")]
            pattern.append("[^\n]*".join(parts) + r"\n")
    text = "".join(line.rstrip() + "\n" for line in actual.splitlines())
    return re.fullmatch("".join(pattern), text) is not None
