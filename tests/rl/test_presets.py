"""Every hyperparameter has a type and a valid range; presets and --set values obey them."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import pytest

from cra_lang.rl.presets import (
    DEEP_SCHEMA,
    PRESETS,
    TABULAR_SCHEMA,
    DeepHyper,
    Param,
    TabularHyper,
    check_hyper,
    get_preset,
    tunable,
)


def test_the_schema_covers_every_tunable_field():
    assert list(TABULAR_SCHEMA) == tunable(TabularHyper)
    assert list(DEEP_SCHEMA) == tunable(DeepHyper)
    assert all(p.doc for p in (*TABULAR_SCHEMA.values(), *DEEP_SCHEMA.values()))


def test_every_preset_obeys_the_schema():
    for preset in PRESETS.values():
        hypers = [*preset.algos.values(), *([preset.default] if preset.default else [])]
        assert hypers, preset.name
        for h in hypers:
            check_hyper(h, TABULAR_SCHEMA if preset.family == "tabular" else DEEP_SCHEMA)


@pytest.mark.parametrize("text", ["abc", "nan", "inf", "-5", "0", "2", ""])
def test_bad_learning_rates_are_refused(text):
    with pytest.raises(ValueError, match=r"lr=.*must be a number in \(0, 1\]"):
        TABULAR_SCHEMA["lr"].parse(text)


def test_parse_gives_the_declared_type():
    assert TABULAR_SCHEMA["lr"].parse("1") == 1.0 and isinstance(
        TABULAR_SCHEMA["lr"].parse("1"), float)
    assert TABULAR_SCHEMA["rm_horizon"].parse("12") == 12
    assert TABULAR_SCHEMA["rm_horizon"].parse("none") is None
    with pytest.raises(ValueError, match="an integer"):
        TABULAR_SCHEMA["rm_horizon"].parse("1.5")
    with pytest.raises(ValueError):
        TABULAR_SCHEMA["gamma"].parse("none")  # not optional
    assert DEEP_SCHEMA["net_arch"].parse("128,64") == (128, 64)
    with pytest.raises(ValueError):
        DEEP_SCHEMA["net_arch"].parse("64,-1")
    assert TABULAR_SCHEMA["q_init"].parse("-3.5") == -3.5  # unbounded, but finite
    with pytest.raises(ValueError):
        TABULAR_SCHEMA["q_init"].parse("-inf")


def test_bounds_are_inclusive_unless_open():
    p = Param("x", "float", 0.0, 1.0)
    p.check(0.0)
    p.check(1.0)
    with pytest.raises(ValueError):
        Param("x", "float", 0.0, 1.0, low_open=True).check(0.0)
    with pytest.raises(ValueError):
        p.check(True)  # a bool is not a number here
    assert "[0, 1]" in p.describe() and "(0, 1]" in TABULAR_SCHEMA["lr"].describe()


def test_a_hyperparameter_set_out_of_range_cannot_be_built():
    with pytest.raises(ValueError, match="gamma"):
        TabularHyper(gamma=2.0)
    with pytest.raises(ValueError, match="batch_size"):
        replace(get_preset("smoke").default, batch_size=0)
    assert math.isclose(DeepHyper("x", learning_rate=1e-3).learning_rate, 1e-3)
    DeepHyper("x", net_arch=[32, 32])  # from a config.json, where tuples are lists


def test_unknown_preset_suggests_a_name():
    with pytest.raises(KeyError, match=r"did you mean 'a3-sparse'"):
        get_preset("a3-spars")


def test_later_fields_are_written_only_when_set():
    """high_lr / reject_options (HRM as reward_machines has it) leave a preset's dict as it was
    before they existed unless set, so directories written then still resume."""
    h = TabularHyper()
    d = h.to_dict()
    assert "high_lr" not in d and "reject_options" not in d
    assert TabularHyper(**d) == h
    d2 = replace(h, high_lr=0.1, reject_options=0).to_dict()
    assert d2["high_lr"] == 0.1 and d2["reject_options"] == 0
    assert TabularHyper(**d2).reject_options == 0
    with pytest.raises(ValueError):
        TabularHyper(reject_options=2)


def test_actor_rows_is_a_choice_left_out_of_the_dict_at_all():
    """actor_rows (all/real) at its default leaves a deep preset's dict as it was (the SAC
    studies written before it existed still resume); real is part of the identity."""
    h = DeepHyper("x")
    assert h.actor_rows == "all" and "actor_rows" not in h.to_dict()
    real = replace(h, actor_rows="real")
    assert real.to_dict()["actor_rows"] == "real" and DeepHyper(**real.to_dict()) == real
    with pytest.raises(ValueError, match="actor_rows='some': must be one of all, real"):
        DEEP_SCHEMA["actor_rows"].parse("some")


def test_obs_normalize_is_a_choice_left_out_of_the_dict_when_off():
    """obs_normalize (off/box) is typed like the other fields and, at its default, leaves a
    deep preset's dict as it was before it existed (experiments written then still resume)."""
    h = DeepHyper("x")
    assert h.obs_normalize == "off" and "obs_normalize" not in h.to_dict()
    assert DeepHyper(**h.to_dict()) == h
    box = replace(h, obs_normalize="box")
    assert box.to_dict()["obs_normalize"] == "box" and DeepHyper(**box.to_dict()) == box
    assert DEEP_SCHEMA["obs_normalize"].parse("box") == "box"
    with pytest.raises(ValueError, match="obs_normalize='on': must be one of off, box"):
        DEEP_SCHEMA["obs_normalize"].parse("on")
    with pytest.raises(ValueError):
        DeepHyper("x", obs_normalize="on")


def test_puck_search_is_the_search_point_it_names():
    """The shipped `puck-search` preset holds exactly the values its committed search point
    trained with (A.4 + target_update_interval 250 + learning_rate 1e-3), name aside."""
    point = Path(__file__).resolve().parents[2] / "docs/results/puckworld/search"
    config = json.loads((point / "dense_tui250_lr1e-3/config.json").read_text())
    trained = {k: v for k, v in config["hypers"]["cdqn"].items() if k != "name"}
    shipped = {k: v for k, v in PRESETS["puck-search"].default.to_dict().items() if k != "name"}
    shipped["net_arch"] = list(shipped["net_arch"])  # JSON has no tuples
    assert trained == shipped


def test_puck_best_is_the_search_point_it_names():
    """`puck-best` holds exactly the values of the fourth round's best point (10 seeds)."""
    point = Path(__file__).resolve().parents[2] / "docs/results/puckworld/search_100k"
    config = json.loads((point / "dense_tui250_lr1e-3_norm,gamma=0.95/config.json").read_text())
    trained = {k: v for k, v in config["hypers"]["cdqn"].items() if k != "name"}
    shipped = {k: v for k, v in PRESETS["puck-best"].default.to_dict().items() if k != "name"}
    shipped["net_arch"] = list(shipped["net_arch"])
    assert trained == shipped


def test_puck_k4_is_the_lever_point_it_names():
    """`puck-k4` holds exactly the values of issue 29's best lever point (k = 4, thermometer),
    and gives the option layer, which refuses action repeat, the same values without it."""
    point = Path(__file__).resolve().parents[2] / "docs/results/puckworld/levers2/k4_thermo"
    config = json.loads((point / "config.json").read_text())
    trained = {k: v for k, v in config["hypers"]["cdqn"].items() if k != "name"}
    preset = PRESETS["puck-k4"]
    shipped = {k: v for k, v in preset.hyper("cdqn").to_dict().items() if k != "name"}
    shipped["net_arch"] = list(shipped["net_arch"])
    assert trained == shipped
    for algo in ("hcra-dqn", "hrm-dqn"):
        h = preset.hyper(algo)
        assert h.action_repeat == 1 and h.counter_encoding == "thermometer"
