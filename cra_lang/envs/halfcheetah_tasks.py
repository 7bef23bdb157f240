"""Counting tasks on MuJoCo HalfCheetah: position labels and velocity features.

``HalfCheetahPos-v5`` (registered by `cra_lang.envs`) is gymnasium's ``HalfCheetah-v5`` with
the torso's x position kept in the observation (18 numbers instead of 17), as the
reward_machines project does ("the current position is key for our tasks"): a policy that must
turn at markers has to see where it is.  Episodes are 1000 steps (the v5 registration).

Two labellings, both on ``info["x_position"]`` after the step:

* `laps` — for ``specs/halfcheetah/laps.cra``: ``east`` when x > MARKER, ``west`` when
  x < -MARKER (exclusive), and the features ``vx`` (``info["x_velocity"]``, clipped to
  [-VX_MAX, VX_MAX]: the declared range must bound it) and ``ctrl`` (``info["reward_ctrl"]``,
  the negated control cost, in [-0.6, 0] for v5's weight 0.1 and actions in [-1, 1]^6);
* `rm_events` — the event detector of reward_machines' ``half_cheetah_environment.py``
  (``MyHalfCheetahEnv.get_events``): a x > 10, b x < -10, c x > 2, d x < -2, e x > 4, f x > 6,
  g x > 8 (not exclusive), for the imported ``specs/halfcheetah/rm_t1.cra``; ``ctrl`` too.

MuJoCo is an optional extra (``pip install 'cra-lang[mujoco]'``); this module itself needs only
gymnasium and numpy, so its labelling functions can be tested on synthetic infos.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cra_lang.envs.labelling import Labelling

MARKER = 2.0
"""|x| a lap must pass at each end (reward_machines' t1 uses the same 2)."""
VX_MAX = 20.0
CTRL_MIN = -0.6
RM_THRESHOLDS = (("a", 10.0, 1), ("b", -10.0, -1), ("c", 2.0, 1), ("d", -2.0, -1),
                 ("e", 4.0, 1), ("f", 6.0, 1), ("g", 8.0, 1))
"""(proposition, threshold, side): side 1 means x > threshold, -1 means x < threshold."""


def lap_labels(obs: Any, action: Any, next_obs: Any, info: dict[str, Any]) -> set[str]:
    """``east`` past +MARKER, ``west`` past -MARKER, nothing in between."""
    x = float(info["x_position"])
    if x > MARKER:
        return {"east"}
    if x < -MARKER:
        return {"west"}
    return set()


def _ctrl(info: dict[str, Any]) -> float:
    # clipped as a Python float: MuJoCo's float32 reward_ctrl clipped in float32 rounds -0.6 to
    # -0.6000000238, outside the declared range (a LabellingError mid-run)
    return float(np.clip(float(info.get("reward_ctrl", 0.0)), CTRL_MIN, 0.0))


def lap_features(obs: Any, action: Any, next_obs: Any, info: dict[str, Any]
                 ) -> dict[str, float]:
    """``vx`` (clipped x velocity) and ``ctrl`` of s'; 0 at reset (no step yet)."""
    if action is None:
        return {"vx": 0.0, "ctrl": 0.0}
    vx = float(np.clip(float(info["x_velocity"]), -VX_MAX, VX_MAX))
    return {"vx": vx, "ctrl": _ctrl(info)}


def rm_events(obs: Any, action: Any, next_obs: Any, info: dict[str, Any]) -> set[str]:
    """reward_machines' HalfCheetah events (``get_events``), as a set of propositions."""
    x = float(info["x_position"])
    return {p for p, t, side in RM_THRESHOLDS if (x - t) * side > 0}


def rm_features(obs: Any, action: Any, next_obs: Any, info: dict[str, Any]
                ) -> dict[str, float]:
    """``ctrl``: reward_machines' ``RewardControl`` (``s_info['reward_ctrl']``)."""
    return {"ctrl": 0.0 if action is None else _ctrl(info)}


laps = Labelling(labels=lap_labels, propositions=("east", "west"), exclusive=True,
                 features=lap_features,
                 feature_spec={"vx": (None, -VX_MAX, VX_MAX), "ctrl": (None, CTRL_MIN, 0.0)})
"""``--labels cra_lang.envs.halfcheetah_tasks:laps`` (specs/halfcheetah/laps.cra)."""

rm = Labelling(labels=rm_events, propositions=tuple(p for p, _, _ in RM_THRESHOLDS),
               features=rm_features, feature_spec={"ctrl": (None, CTRL_MIN, 0.0)})
"""``--labels cra_lang.envs.halfcheetah_tasks:rm`` (specs/halfcheetah/rm_t1*.cra)."""
