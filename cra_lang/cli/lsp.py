"""`cra lsp`: the editor server (Language Server Protocol over standard input and output).

Needs the `lsp` extra (pygls); without it the command names the pip line and exits 2.
"""

from __future__ import annotations

import argparse

from cra_lang.extras import EXIT_USAGE, require_extra

HELP = "run the editor server (Language Server Protocol over stdio; needs the lsp extra)"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.description = ("The .cra editor server: diagnostics, hover, go to definition, completion "
                     "and formatting over the Language Server Protocol (docs/language.md, "
                     "'Editor support').")
    p.add_argument("--stdio", action="store_true",
                   help="talk over standard input and output (the default and only transport; "
                   "accepted because editors pass it)")


def run(args: argparse.Namespace) -> int:
    if not require_extra(("pygls", "lsprotocol"), "lsp", "cra lsp"):
        return EXIT_USAGE
    from cra_lang.lsp.server import serve

    serve()
    return 0
