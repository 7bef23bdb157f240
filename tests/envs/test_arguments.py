"""`--env-arg` values are typed as written and checked against the env's constructor
(issue 30, item 1: `is_slippery=False` reached FrozenLake as the truthy string "False")."""

from __future__ import annotations

import math

import pytest

import cra_lang.envs  # noqa: F401  (registers the shipped worlds)
from cra_lang.envs.arguments import (
    EnvArgError,
    check_env_kwargs,
    expected_kinds,
    parse_items,
    parse_value,
)


@pytest.mark.parametrize("text, value", [
    ("False", False), ("false", False), ("TRUE", True), ("none", None), ("None", None),
    ("null", None), ("3", 3), ("-2", -2), ("1_000", 1000), ("0.25", 0.25), ("1e3", 1000.0),
    ("[1, 2]", [1, 2]), ('{"a": [true]}', {"a": [True]}), ('"False"', "False"),
    ("'7'", "7"), ("8x8", "8x8"), ("{N}", "{N}"), ("", ""),
])
def test_values_are_typed_as_a_person_writes_them(text, value):
    got = parse_value(text)
    assert got == value and type(got) is type(value)


def test_numbers_keep_the_types_they_had_before_typing():
    """int() then float(), as the old parser did, so numeric experiments keep their identity."""
    assert math.isinf(parse_value("inf")) and math.isnan(parse_value("nan"))
    assert parse_items(["n_min=2", "rate=0.5", "name=abc"]) == {"n_min": 2, "rate": 0.5,
                                                               "name": "abc"}


@pytest.mark.parametrize("item, message", [
    ("x=[1, 2", "--env-arg x=[1, 2: is not valid JSON"),
    ("novalue", "--env-arg 'novalue' is not KEY=VALUE"),
    ("=3", "is not KEY=VALUE"),
])
def test_malformed_flags(item, message):
    with pytest.raises(EnvArgError, match=None) as err:
        parse_items([item])
    assert message in str(err.value)


def test_the_constructor_is_read_from_the_registry():
    params, open_ended = expected_kinds("FrozenLake-v1")
    assert not open_ended
    assert params["is_slippery"] == {"bool"} and params["map_name"] == {"str"}
    assert params["max_episode_steps"] == {"int", "none"}  # gym.make's own
    assert expected_kinds("no-such-env-v9") is None


def test_a_mismatch_names_the_parameter():
    with pytest.raises(EnvArgError) as err:
        check_env_kwargs("FrozenLake-v1", {"is_slippery": "maybe"})
    assert str(err.value) == ("--env-arg is_slippery=\"maybe\": FrozenLake-v1 expects true "
                              "or false for 'is_slippery', got a string")
    with pytest.raises(EnvArgError, match="expects true or false for 'is_slippery', got an "
                                          "integer"):
        check_env_kwargs("FrozenLake-v1", {"is_slippery": 0})
    with pytest.raises(EnvArgError, match="LetterWorld-v0 expects an integer for 'n_min', "
                                          "got a float"):
        check_env_kwargs("LetterWorld-v0", {"n_min": 2.5})


def test_an_unknown_name_gets_a_did_you_mean():
    with pytest.raises(EnvArgError, match=r"takes no argument 'is_slipery' \(did you mean "
                                          r"'is_slippery'\?\)"):
        check_env_kwargs("FrozenLake-v1", {"is_slipery": False})


def test_what_fits_passes_and_text_wanted_as_text_stays_text():
    assert check_env_kwargs("FrozenLake-v1", {"is_slippery": False, "map_name": 8,
                                              "success_rate": 1, "max_episode_steps": 50}) == {
        "is_slippery": False, "map_name": "8", "success_rate": 1, "max_episode_steps": 50}
    # a constructor taking **kwargs (DoorCycles) or an unknown id is not second-guessed
    assert check_env_kwargs("no-such-env-v9", {"x": "y"}) == {"x": "y"}
