"""Session set-up shared by every test process (pytest-xdist workers included).

Torch's CPU numerics are requested before any test imports torch: MKL and ATen read their
settings at their first kernel call, and a test that builds a trainer after another test ran
a torch operation would otherwise find MKL's reproducible mode locked off
(`cra_lang.rl.deep.numerics`).  The mode is the default one, or `CRA_NUMERICS`'s.
"""

from __future__ import annotations

from cra_lang.rl.deep.numerics import request

request()
