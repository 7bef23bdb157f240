"""The `cra` command line: builds the argument parser from the subcommand modules and
dispatches.  Exit codes: 0 ok, 1 the spec or the input has errors, 2 usage.

`cra check` and `cra compile` import only the language core (Lark only to report a syntax
error; `check` no numpy): no torch, gymnasium or matplotlib on their path, and only their own
subcommand module (`build_parser(command)`), so they start fast.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from cra_lang.lang.diagnostics import CraError
from cra_lang.lang.params import ParamUsageError

COMMANDS = ("check", "compile", "simulate", "import_rm", "analyze", "report", "diff", "train",
            "plot", "pack", "bench", "from_pattern", "from_ltlf", "fmt", "lsp", "view",
            "probe")
"""Subcommands, each a module `cra_lang.cli.<name>` with HELP, add_arguments(parser) and
run(args) -> exit code.  Heavy imports stay inside `run`, so building the parser is cheap."""


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The whole `cra` parser; with `command` (a name of COMMANDS), the parser of that one
    subcommand alone.  Both read an argument list that starts with `command` the same way (the
    top-level help and the "invalid choice" error, the only texts that list the subcommands,
    need another first argument), and `cra check` does not import `train` or `bench` to start."""
    p = argparse.ArgumentParser(prog="cra", description="Counting reward automata: check, "
                                "compile, analyse and train on .cra specs.")
    p.add_argument("--version", action="version", version="cra-lang 0.1.0")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in COMMANDS:
        if command is not None and name != command:
            continue
        mod = importlib.import_module(f"cra_lang.cli.{name}")
        sp = sub.add_parser(name.replace("_", "-"), help=mod.HELP)
        mod.add_arguments(sp)
        sp.set_defaults(func=mod.run)
    return p


def _command(argv: list[str]) -> str | None:
    """The subcommand when the arguments start with one, else None."""
    name = argv[0].replace("-", "_") if argv else ""
    return name if name in COMMANDS else None


def _out_of_memory(err: BaseException) -> bool:
    """A failed allocation: MemoryError, or torch's allocators (RuntimeErrors; torch is not
    imported here, so they are recognised by class name and the CPU allocator's message)."""
    if isinstance(err, MemoryError):
        return True
    return isinstance(err, RuntimeError) and (type(err).__name__ == "OutOfMemoryError"
                                              or "can't allocate memory" in str(err))


def _first_line(err: BaseException) -> str:
    text = str(err).strip().splitlines()
    return text[0] if text else type(err).__name__


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(_command(argv))
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except CraError as err:
        print(err.render(), file=sys.stderr)
        return 1
    except ParamUsageError as err:  # a --param the spec does not declare: usage, like argparse
        print(f"cra: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        return 0
    except Exception as err:  # never a traceback for users unless asked for
        if os.environ.get("CRA_DEBUG"):
            raise
        if _out_of_memory(err):
            print(f"error: out of memory ({_first_line(err)}): the flags or the spec ask for "
                  f"more than this machine has (cra train: fewer --seeds, a smaller net_arch, "
                  f"batch_size or buffer_size)", file=sys.stderr)
            return 1
        print(f"internal error: {type(err).__name__}: {err}\n"
              f"(set CRA_DEBUG=1 for a traceback and please report it)", file=sys.stderr)
        return 3


if __name__ == "__main__":
    sys.exit(main())
