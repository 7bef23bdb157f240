"""The one label reader: unknown propositions dropped, cached, bad labels named."""

from __future__ import annotations

import pytest

from cra_lang import load_machine
from cra_lang.rl.labels import LabelReader
from tests.rl.tabular.corridor import SPEC


def test_labels_map_to_the_alphabet_and_ignore_unknown_propositions():
    m = load_machine(SPEC)
    read = LabelReader(m)
    assert read(frozenset({"a"})) == m.label_index({"a"})
    assert read({"a", "weather"}) == m.label_index({"a"})  # any iterable; unknown dropped
    assert read([]) == m.label_index(set())
    assert read.cache[frozenset({"a", "weather"})] == m.label_index({"a"})


def test_an_impossible_label_names_what_the_env_reported():
    read = LabelReader(load_machine(SPEC))  # a and g are exclusive
    with pytest.raises(ValueError, match=r"environment reported labels \['a', 'g'\]"):
        read({"a", "g"})
