"""Labelled gymnasium environments for cra-lang (Bester 2024, Chapter 4).

Importing this package registers:

* ``LetterWorld-v0``      the A^N B C^N world (Section 4.2.2);
* ``LetterWorldMarkov-v0`` the same, observing (cell, A replaced) so labels are Markov;
* ``OfficeWorld-v0``      the classic OfficeWorld map (Icarte et al. 2022);
* ``OfficeWorldMail-v0``  OfficeWorld with a per-episode amount of mail (Section 4.5.2);
* ``PuckWorld-v0``        extended PuckWorld with three targets and an enemy (Section 4.6.3);
* ``LabelledGym-v0``      any gymnasium env labelled by a user's function (`labelling`);
* ``DoorCycles-Symbolic-v0``, ``DoorCycles-Flat-v0``  the MiniGrid counting task
  (`minigrid_tasks`; needs the minigrid extra, imported only when one is made);
* ``HalfCheetahPos-v5``   gymnasium's HalfCheetah-v5 observing its x position too, for the
  counting tasks of `halfcheetah_tasks` (needs the mujoco extra).

Every environment truncates its own episodes (``max_steps`` constructor argument), so no
TimeLimit wrapper is registered; ``gym.make(id, max_steps=...)`` changes the length.
"""

from __future__ import annotations

import gymnasium as gym

from cra_lang.envs.base import LabelledEnv
from cra_lang.envs.labelling import ENV_ID as LABELLED_ID
from cra_lang.envs.labelling import LabelledGym, Labelling, LabellingError
from cra_lang.envs.letterworld import LetterWorld, LetterWorldMarkov
from cra_lang.envs.officeworld import OfficeWorld, OfficeWorldMail
from cra_lang.envs.puckworld import PuckWorld

ENV_IDS: dict[str, str] = {
    "LetterWorld-v0": "cra_lang.envs.letterworld:LetterWorld",
    "LetterWorldMarkov-v0": "cra_lang.envs.letterworld:LetterWorldMarkov",
    "OfficeWorld-v0": "cra_lang.envs.officeworld:OfficeWorld",
    "OfficeWorldMail-v0": "cra_lang.envs.officeworld:OfficeWorldMail",
    "PuckWorld-v0": "cra_lang.envs.puckworld:PuckWorld",
}
"""The shipped worlds (LabelledGym-v0 needs arguments, so it is registered apart)."""

for _env_id, _entry_point in ENV_IDS.items():
    if _env_id not in gym.registry:
        gym.register(id=_env_id, entry_point=_entry_point)
OPTIONAL_IDS: dict[str, str] = {
    "DoorCycles-Symbolic-v0": "cra_lang.envs.minigrid_tasks:make_symbolic",
    "DoorCycles-Flat-v0": "cra_lang.envs.minigrid_tasks:make_flat",
}
"""Worlds on optional extras: string entry points, so their packages load only when made."""

for _env_id, _entry_point in OPTIONAL_IDS.items():
    if _env_id not in gym.registry:
        gym.register(id=_env_id, entry_point=_entry_point)
if "HalfCheetahPos-v5" not in gym.registry:
    gym.register(id="HalfCheetahPos-v5", max_episode_steps=1000,
                 entry_point="gymnasium.envs.mujoco.half_cheetah_v5:HalfCheetahEnv",
                 kwargs={"exclude_current_positions_from_observation": False})
if LABELLED_ID not in gym.registry:
    gym.register(id=LABELLED_ID, entry_point="cra_lang.envs.labelling:LabelledGym")

__all__ = [
    "ENV_IDS",
    "OPTIONAL_IDS",
    "LabelledEnv",
    "LabelledGym",
    "Labelling",
    "LabellingError",
    "LetterWorld",
    "LetterWorldMarkov",
    "OfficeWorld",
    "OfficeWorldMail",
    "PuckWorld",
]
