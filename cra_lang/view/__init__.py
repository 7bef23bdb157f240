"""Seeing a machine: its drawing, a stepper for traces, the sizes `cra analyze` reports.

`cra view` writes them as one self-contained HTML page (`page`); in a notebook a Spec or a
Machine displays as the same widget (`notebook`), and `Stepper` shows a trace stepped on it.
"""

from cra_lang.view.notebook import Stepper

__all__ = ["Stepper"]
