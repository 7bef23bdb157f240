"""`--env-arg KEY=VALUE`: typed values, checked against what the environment's constructor says.

A flag's value is text; gymnasium passes it on as given, so `is_slippery=False` used to reach
FrozenLake as the (truthy) string "False".  `parse_value` types it the way a person writes it:
integers and floats as before (so experiments whose values were numbers keep their identity),
`true`/`false` (any case), `none`/`null`, JSON lists and objects, and a quoted string stays the
string inside the quotes.  Anything else stays text.

`check_env_kwargs` then reads the registered constructor (gymnasium's entry point and the
registration's kwargs) with `inspect.signature`: an unknown name (when the constructor takes no
`**kwargs`) or a value of the wrong type for a parameter whose annotation or default says what
it expects is an `EnvArgError` naming the parameter.  Nothing is evaluated: annotations are
read as text (`int | None`), never resolved, and a constructor that cannot be read is not
checked (gymnasium then reports what it reports).
"""

from __future__ import annotations

import importlib
import inspect
import json
import math
import re
from collections.abc import Mapping
from typing import Any

from cra_lang.lang.diagnostics import did_you_mean

PLACEHOLDER = re.compile(r"\{[A-Za-z_][A-Za-z0-9_]*\}")
"""`{N}`: a sweep's parameter, filled in per point (cli/train.py), so not JSON."""

MAKE_KWARGS: dict[str, frozenset[str]] = {
    "max_episode_steps": frozenset({"int", "none"}),
    "disable_env_checker": frozenset({"bool", "none"}),
    "autoreset": frozenset({"bool"}),
    "apply_api_compatibility": frozenset({"bool"}),
}
"""What `gym.make` itself takes besides the constructor's arguments, and their types."""

_TRUE, _FALSE, _NONE = {"true"}, {"false"}, {"none", "null"}
_KIND_OF_NAME = {
    "bool": "bool", "int": "int", "float": "float", "str": "str", "None": "none",
    "NoneType": "none", "list": "list", "tuple": "list", "Sequence": "list", "dict": "dict",
    "Mapping": "dict",
}
_WORDS = {"bool": "true or false", "int": "an integer", "float": "a number", "str": "a string",
          "none": "none", "list": "a JSON list", "dict": "a JSON object"}
_GOT = {"bool": "a boolean", "int": "an integer", "float": "a float", "str": "a string",
        "none": "none", "list": "a list", "dict": "an object"}


class EnvArgError(ValueError):
    """A `--env-arg` that cannot be right: one line naming the parameter (exit 2)."""


def parse_value(text: str) -> Any:
    """The typed value of `--env-arg KEY=TEXT` (EnvArgError for malformed JSON)."""
    for conv in (int, float):  # first, exactly as before typing: numbers keep their identity
        try:
            return conv(text)
        except ValueError:
            pass
    word = text.strip().lower()
    if word in _TRUE:
        return True
    if word in _FALSE:
        return False
    if word in _NONE:
        return None
    stripped = text.strip()
    if len(stripped) >= 2 and stripped[0] == stripped[-1] and stripped[0] in "\"'":
        return stripped[1:-1]
    if stripped[:1] in ("[", "{") and not PLACEHOLDER.fullmatch(stripped):
        try:
            return json.loads(stripped)
        except json.JSONDecodeError as err:
            raise EnvArgError(f"is not valid JSON ({err.msg} at character {err.pos + 1}); "
                              f"quote it to pass a string") from None
    return text


def parse_items(items: list[str]) -> dict[str, Any]:
    """`--env-arg` flags (KEY=VALUE each) as a dict of typed values (EnvArgError)."""
    out: dict[str, Any] = {}
    for item in items:
        key, sep, val = item.partition("=")
        if not sep or not key:
            raise EnvArgError(f"--env-arg {item!r} is not KEY=VALUE")
        try:
            out[key] = parse_value(val)
        except EnvArgError as err:
            raise EnvArgError(f"--env-arg {key}={val}: {err}") from None
    return out


def _kind(value: Any) -> str:
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "int"
    if isinstance(value, float):
        return "float"
    if isinstance(value, str):
        return "str"
    if isinstance(value, (list, tuple)):
        return "list"
    if isinstance(value, dict):
        return "dict"
    return type(value).__name__


def _annotation_kinds(annotation: Any) -> frozenset[str] | None:
    """The kinds an annotation allows (`int | None` -> {int, none}), None when any part is a
    type we do not know (`Cell`, `Callable[...]`): then nothing is checked."""
    if annotation is inspect.Parameter.empty:
        return None
    text = annotation if isinstance(annotation, str) else getattr(annotation, "__name__", None)
    if text is None:  # a typing construct (Optional[int], int | None at run time): its repr
        text = repr(annotation).replace("typing.", "")
    text = text.replace("Optional[", "Union[None, ") if text.startswith("Optional[") else text
    if text.startswith("Union[") and text.endswith("]"):
        text = text[len("Union["):-1].replace(",", "|")
    kinds = set()
    for part in _top_level(text, "|"):
        name = part.strip().split("[", 1)[0].strip().rsplit(".", 1)[-1]
        kind = _KIND_OF_NAME.get(name)
        if kind is None:
            return None
        kinds.add(kind)
    return frozenset(kinds) or None


def _top_level(text: str, sep: str) -> list[str]:
    """`text` split on `sep` outside brackets (`tuple[int, int] | None`)."""
    parts, depth, start = [], 0, 0
    for i, ch in enumerate(text):
        depth += ch == "["
        depth -= ch == "]"
        if ch == sep and depth == 0:
            parts.append(text[start:i])
            start = i + 1
    parts.append(text[start:])
    return parts


def _default_kinds(default: Any) -> frozenset[str] | None:
    kind = _kind(default)
    if default is inspect.Parameter.empty or kind == "none":
        return None
    return frozenset({kind} | ({"int"} if kind == "float" else set()))


def expected_kinds(env_id: str) -> tuple[dict[str, frozenset[str] | None], bool] | None:
    """{parameter: the kinds it accepts (None: unknown)} of `env_id`'s constructor, and whether
    it takes any other name (`**kwargs`); None when the constructor cannot be read."""
    import gymnasium as gym

    try:
        module, _, name = env_id.rpartition(":")
        if module:  # "minigrid:MiniGrid-...": gym.make imports the module the same way
            importlib.import_module(module)
        spec = gym.spec(name)
        entry = spec.entry_point
        creator = gym.envs.registration.load_env_creator(entry) if isinstance(entry, str) \
            else entry
        signature = inspect.signature(creator)
    except Exception:  # unknown id, missing extra, a constructor we cannot inspect
        return None
    registered = dict(spec.kwargs or {})
    params: dict[str, frozenset[str] | None] = {}
    open_ended = False
    for p in signature.parameters.values():
        if p.kind is inspect.Parameter.VAR_KEYWORD:
            open_ended = True
            continue
        if p.kind is inspect.Parameter.VAR_POSITIONAL:
            continue
        kinds = _annotation_kinds(p.annotation)
        if kinds is None:
            default = registered.get(p.name, p.default)
            kinds = _default_kinds(default)
        params[p.name] = kinds
    params.update(MAKE_KWARGS)
    return params, open_ended


def _coerce(key: str, value: Any, kinds: frozenset[str], env_id: str) -> Any:
    kind = _kind(value)
    if kind in kinds:
        return value
    if kind == "int" and "float" in kinds:
        return value  # Python takes an int where a float is meant
    if "str" in kinds and kind in ("int", "float", "bool", "none"):
        return _text_of(value)  # the user wrote text the constructor wants as text
    allowed = " or ".join(_WORDS.get(k, k) for k in sorted(kinds))
    shown = json.dumps(value) if kind != "float" or math.isfinite(value) else str(value)
    raise EnvArgError(f"--env-arg {key}={shown}: {env_id} expects {allowed} for {key!r}, "
                      f"got {_GOT.get(kind, kind)}")


def _text_of(value: Any) -> str:
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)


def check_env_kwargs(env_id: str, kwargs: Mapping[str, Any]) -> dict[str, Any]:
    """`kwargs` checked against `env_id`'s constructor (EnvArgError naming the parameter);
    values the constructor wants as text but were typed (`name=7`) are given back as text."""
    found = expected_kinds(env_id)
    if found is None:
        return dict(kwargs)
    params, open_ended = found
    out: dict[str, Any] = {}
    for key, value in kwargs.items():
        if key not in params:
            if open_ended:
                out[key] = value
                continue
            known = sorted(k for k in params if k not in MAKE_KWARGS)
            raise EnvArgError(f"--env-arg {key}: {env_id} takes no argument {key!r}"
                              f"{did_you_mean(key, known)} (it takes: {', '.join(known)})")
        kinds = params[key]
        out[key] = value if kinds is None else _coerce(key, value, kinds, env_id)
    return out


__all__ = ["EnvArgError", "check_env_kwargs", "expected_kinds", "parse_items", "parse_value"]
