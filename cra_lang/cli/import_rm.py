"""`cra import-rm`: reward_machines text format -> a clean `.cra` spec (Theorem 4)."""

from __future__ import annotations

import argparse

HELP = "convert a reward machine in the reward_machines text format to a .cra spec"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from cra_lang.lang.rm_front import add_import_rm_arguments

    add_import_rm_arguments(parser)


def run(args: argparse.Namespace) -> int:
    from cra_lang.lang.rm_front import main_import_rm

    return main_import_rm(args)
