"""Subcommands beyond the language core, each a module with `add_arguments` and `run`.

They are imported when argparse is built, so their top level must stay light: heavy
dependencies (gymnasium, torch, matplotlib) are imported inside `run`.
"""
