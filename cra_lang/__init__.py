"""cra-lang: counting reward automata as a language, a compiler and RL tooling.

The public API is deliberately small: `load` parses and checks a spec, `compile` lowers it to an
executable `Machine`.  Heavy dependencies (gymnasium, torch) are imported only by the modules
that need them, so that `cra check` starts fast.
"""

from cra_lang.api import compile, load, load_machine

__all__ = ["compile", "load", "load_machine"]
__version__ = "0.1.0"
