"""The doc-example harness itself: its parser, its matcher, and that it fails when a page's
promise is broken (a harness that cannot fail would let the docs drift)."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.docs.markdown import PageError, blocks, commands, output_matches
from tests.docs.test_examples import Scratch

PAGE = """# A page

```console
$ echo one \\
    two
one two
$ printf 'a\\nb\\nc\\n'
a
...
$ false
[exit 1]
```

<!-- doc-test: skip needs a GPU -->
```python
raise SystemExit("never run")
```

<!-- doc-test: slow -->
```bash
true
```

```text
not run
```
"""


def _page(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "page.md"
    path.write_text(text)
    return path


def test_blocks_and_their_directives(tmp_path):
    found = blocks(_page(tmp_path, PAGE), "page.md")
    assert [(b.lang, b.line, b.executed, b.slow) for b in found] == [
        ("console", 3, True, False), ("python", 15, False, False), ("bash", 20, True, True),
        ("text", 24, False, False)]
    assert found[1].directives == {"skip": "needs a GPU"}
    cmds = commands(found[0])
    assert [(c.line, c.text, c.expected, c.exit_code) for c in cmds] == [
        (4, "echo one \\\n    two", ["one two"], 0), (7, "printf 'a\\nb\\nc\\n'", ["a", "..."], 0),
        (10, "false", [], 1)]


@pytest.mark.parametrize("text, message", [
    ("```\nbare\n```\n", "a fence must say what it holds"),
    ("```pyton\nx\n```\n", "got 'pyton'"),
    ("```python\nnever closed\n", "the fence is never closed"),
    ("<!-- doc-test: skip -->\n```python\nx\n```\n", "skip needs an argument"),
    ("<!-- doc-test: later -->\n```python\nx\n```\n", "unknown doc-test directive 'later'"),
])
def test_a_page_that_breaks_the_convention_is_refused(tmp_path, text, message):
    with pytest.raises(PageError, match=message):
        blocks(_page(tmp_path, text), "page.md")


def test_output_matching():
    assert output_matches(["a", "...", "d"], "a\nb\nc\nd\n")
    assert output_matches(["a", "...", "b"], "a\nb\n")  # `...` may be no line at all
    assert output_matches(["took ... ms"], "took 2.4 ms   \n")  # trailing spaces ignored
    assert not output_matches(["a", "b"], "a\nb\nc\n")
    assert not output_matches(["took ... ms"], "took 2.4\nms\n")  # within one line only
    assert not output_matches(["x (y)"], "x y\n")  # the rest is literal


@pytest.mark.parametrize("body, message", [
    ("$ echo hello\nhello world\n", "but the page shows"),
    ("$ sh -c 'exit 3'\n", "exited 3, the page says 0"),
    ("$ true\n[exit 2]\n", "exited 0, the page says 2"),
])
def test_a_broken_promise_fails_the_page(tmp_path, body, message):
    block = blocks(_page(tmp_path, f"```console\n{body}```\n"), "page.md")[0]
    scratch = Scratch(tmp_path)
    with pytest.raises(pytest.fail.Exception, match=message):
        scratch.console(block)


def test_python_blocks_share_a_namespace_and_failures_name_the_block(tmp_path):
    page = _page(tmp_path, "```python\nx = 41\n```\n\n```python\nassert x == 41\nx += 1\n```\n"
                           "\n```python\nassert x == 0, 'drifted'\n```\n")
    first, second, third = blocks(page, "page.md")
    scratch = Scratch(tmp_path)
    try:
        scratch.python(first)
        scratch.python(second)
        with pytest.raises(pytest.fail.Exception, match=r"page.md:10: the Python block failed"
                                                         r"(.|\n)*drifted"):
            scratch.python(third)
    finally:
        scratch.close()


def test_train_commands_get_smoke_budgets(tmp_path):
    block = blocks(_page(tmp_path, "```console\n$ cra train --help | head -1\nusage: ...\n```\n"),
                   "page.md")[0]
    Scratch(tmp_path).console(block)
    shim = (tmp_path / "bin" / "cra").read_text()
    assert '"$@" $CRA_DOCS_TRAIN_FLAGS' in shim


@pytest.mark.parametrize("body, message", [
    ("cra chek x.cra\n", "`cra chek` is no command"),
    ("cra check x.cra [--jsn]\n", "`cra check` takes no --jsn"),
    ("cra train s.cra --env E \\\n    --algo ql --stepz 3\n", "`cra train` takes no --stepz"),
])
def test_a_synopsis_names_real_commands_and_flags(tmp_path, body, message):
    from tests.docs.test_examples import synopsis

    block = blocks(_page(tmp_path, f"```synopsis\n{body}```\n"), "page.md")[0]
    with pytest.raises(pytest.fail.Exception, match=message):
        synopsis(block)
    ok = blocks(_page(tmp_path, "```synopsis\ncra check x.cra [--format json] # note --bogus\n"
                                "cra bench lockstep -- --anything\n```\n"), "page.md")[0]
    synopsis(ok)  # comments and another program's flags are not read
