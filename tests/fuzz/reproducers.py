"""The inputs of issue 10 that crashed the tools, as fixtures: (name, bytes, expected).

`expected` is "ok" (check, compile and simulate succeed) or the start of the one error message
`cra check` must give, located in the file.  Built from `specs/letterworld/anbcn.cra` (`A`).
"""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
A = (ROOT / "specs/letterworld/anbcn.cra").read_text(encoding="utf-8")


def _sub(old: str, new: str) -> bytes:
    assert old in A, old
    return A.replace(old, new, 1).encode("utf-8")


def _ors(n: int) -> str:
    return " or ".join(["A"] * n)


def reproducers() -> list[tuple[str, bytes, str]]:
    many = [f"p{i}" for i in range(3000)]
    disjuncts = (f"machine wide\npropositions {', '.join(many)} exclusive\nstates s\nstart s\n"
                 f"accept d\ns -> d on {' or '.join(many)}\ns -> s otherwise\n").encode()
    return [
        ("or-500", _sub("not (A or B or C)", f"not ({_ors(500)} or B or C)"), "ok"),
        ("and-500", _sub("on A do", "on " + " and ".join(["A"] * 500) + " do"), "ok"),
        ("not-500", _sub("on A do", "on " + "not " * 500 + "A do"), "ok"),
        ("sum-500", _sub("reward 1", "reward " + " + ".join(["0.002"] * 500)), "ok"),
        ("abs-400", _sub("reward 1", "reward " + "abs(" * 400 + "1" + ")" * 400), "ok"),
        ("minus-500", _sub("reward 1", "reward " + "- " * 500 + "1"), "ok"),
        ("parens-5000", _sub("on A do", "on " + "(" * 5000 + "A" + ")" * 5000 + " do"), "ok"),
        ("not-parens-3000", _sub("on A do", "on " + "not (" * 3000 + "A" + ")" * 3000 + " do"),
         "ok"),
        ("disjuncts-3000", disjuncts, "ok"),
        ("not-20000", _sub("on A do", "on " + "not " * 20_000 + "A do"),
         "nesting too deep (limit 10000)"),
        ("counter-init-1e30", _sub("counters n", "counters n = 1" + "0" * 30),
         "the initial value of 'n' 1000000000000000000000000000000 is out of range"),
        ("increment-2^63", _sub("do n += 1", "do n += 9223372036854775808"),
         "the increment of 'n' 9223372036854775808 is out of range"),
        ("horizon-1e27", _sub("horizon 100", "horizon 1" + "0" * 27), "the horizon 1"),
        ("gamma-overflow", _sub("horizon 100", "horizon 2305843009213693952")
         .replace(b"n += 1", b"n += 2"),
         "over the horizon of 2305843009213693952 steps a counter could reach 0 + "
         "2305843009213693952 x 2 = 4611686018427387904"),
        ("gamma-just-fits", _sub("horizon 100", "horizon 4611686018427387903"), "ok"),
        ("digits-5000", _sub("counters n", "counters n = " + "7" * 5000),
         "number out of range: an integer literal of 5000 digits"),
        ("reward-2^100000", _sub("reward 1", "reward 2^100000"), "number out of range"),
        ("reward-1e400", _sub("reward 1", "reward 1e400"), "number out of range"),
        ("reward-tower", _sub("reward 1", "reward 2^2^2^2^2^2"), "number out of range"),
        ("bom", b"\xef\xbb\xbf" + A.encode(), "ok"),
        ("line-5MB", _sub("u0 -> u0   on A", "u0 -> u0   on A" + " " * 5_000_000 + "@"),
         "syntax error: unexpected character '@'"),
        ("name-1MB", _sub("on A do", "on " + "Q" * 1_000_000 + " do"), "unknown proposition"),
        ("latin-1", A.replace("A^N", "A\xe9N").encode("latin-1"), "spec is not valid UTF-8"),
    ]
