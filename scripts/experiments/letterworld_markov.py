"""Compatibility alias: the Markov-observation LetterWorld now lives in the library.

`cra_lang.envs.letterworld.LetterWorldMarkov`, registered as `LetterWorldMarkov-v0` by
`import cra_lang.envs`.  The results in docs/results/letterworld_markov were made with this
module's earlier copy of the same class, under the id `letterworld_markov:LetterWorldMarkov-v0`.
"""

from __future__ import annotations

import gymnasium as gym

from cra_lang.envs.letterworld import LetterWorldMarkov

if "LetterWorldMarkov-v0" not in gym.registry:
    gym.register(id="LetterWorldMarkov-v0", entry_point=LetterWorldMarkov)

__all__ = ["LetterWorldMarkov"]
