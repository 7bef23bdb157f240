"""ProgressLine: rewrites one line in place on a terminal, erases it, is silent otherwise."""

from __future__ import annotations

import io

from cra_lang.cli.progress import ProgressLine
from tests.cli.tty import TTY


def test_silent_when_not_a_terminal():
    s = io.StringIO()
    with ProgressLine("cra x", stream=s) as line:
        line.say("working")
        line.count(1, 3)
    assert s.getvalue() == ""


def test_rewrites_and_erases_on_a_terminal():
    s = TTY()
    with ProgressLine("cra x", stream=s) as line:
        line.say("a long message")
        line.count(2, 3)
    out = s.getvalue()
    assert out.startswith("\rcra x: a long message\rcra x: 2/3")
    assert out.endswith("\r") and "\n" not in out
    # the shorter message is padded over the longer one
    assert out.split("\r")[2] == "cra x: 2/3".ljust(len("cra x: a long message"))
