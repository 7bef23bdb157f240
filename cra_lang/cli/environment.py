"""The environment flags `cra train` and `cra probe` share: `--env-arg` and `--labels`.

Both commands build the same environment from the same flags: typed `--env-arg` values checked
against the env's constructor (`envs/arguments.py`), and, with `--labels MODULE:FUNCTION`,
`LabelledGym-v0` around `--env`.  Nothing heavy at import: the parsers are built from here.
"""

from __future__ import annotations

import argparse
from typing import Any

ENV_ARG_HELP = ("environment constructor argument, typed: true/false, none, integers, floats, "
                "JSON lists/objects; a quoted value stays a string; checked against the "
                "constructor's defaults and annotations")
LABELS_HELP = ("use any gymnasium ENV_ID, labelled by your function labels(obs, action, "
               "next_obs, info) -> set of the spec's propositions (imported by name; see "
               "docs/own_environment.md)")


class EnvFlagError(Exception):
    """A bad environment flag: one line on stderr and exit `code` (2 usage, 1 input)."""

    def __init__(self, message: str, code: int = 2) -> None:
        super().__init__(message)
        self.code = code


def add_env_flags(p: argparse.ArgumentParser) -> None:
    p.add_argument("--env-arg", action="append", default=[], metavar="KEY=VALUE",
                   help=ENV_ARG_HELP)
    p.add_argument("--labels", default=None, metavar="MODULE:FUNCTION", help=LABELS_HELP)


def typed_env_kwargs(items: list[str]) -> dict[str, Any]:
    """--env-arg values, typed (`envs/arguments.py`)."""
    from cra_lang.envs.arguments import EnvArgError, parse_items

    try:
        return parse_items(items)
    except EnvArgError as err:
        raise EnvFlagError(str(err)) from None


def checked_env_kwargs(env_id: str, env_kwargs: dict[str, Any]) -> dict[str, Any]:
    """The values checked against `env_id`'s constructor: a mismatch is one line, exit 2."""
    from cra_lang.envs.arguments import EnvArgError, check_env_kwargs

    try:
        return check_env_kwargs(env_id, env_kwargs)
    except EnvArgError as err:
        raise EnvFlagError(str(err)) from None


def labelled_env(env: str, labels: str, task: Any, spec: str,
                 env_kwargs: dict[str, Any]) -> tuple[str, dict[str, Any]]:
    """(env id, kwargs) of LabelledGym-v0 around `env` with the `labels` function.

    The propositions (and `exclusive`) are the spec's (`task`, its compiled machine) unless
    the labelling module exports a `Labelling` that declares its own; without a registered
    episode limit the spec's horizon becomes one, since a product episode must end.
    """
    from cra_lang.envs.labelling import ENV_ID, Labelling, LabellingError, import_reference

    try:
        obj = import_reference(labels)
    except LabellingError as err:
        raise EnvFlagError(str(err)) from None
    kwargs: dict[str, Any] = {"env": env, "labels": labels}
    if not (isinstance(obj, Labelling) and obj.propositions):
        kwargs.update(propositions=list(task.propositions),
                      exclusive=bool(task.alphabet.exclusive))
    if env_kwargs:
        kwargs["env_kwargs"] = env_kwargs
    if "max_episode_steps" not in env_kwargs and not registered_limit(env):
        if task.horizon is None:
            raise EnvFlagError(f"{env} has no episode limit and spec {spec} no horizon: "
                               f"pass --env-arg max_episode_steps=N")
        kwargs["max_steps"] = int(task.horizon)
    return ENV_ID, kwargs


def registered_limit(env_id: str) -> int | None:
    """The episode limit gymnasium registered for `env_id` (None: none, or no such id)."""
    import gymnasium as gym

    entry = gym.registry.get(env_id)
    return None if entry is None else entry.max_episode_steps
