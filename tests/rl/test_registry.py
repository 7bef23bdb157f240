"""The registry is the one table of algorithm names: every other list agrees with it."""

from __future__ import annotations

import pytest

from cra_lang.rl import registry
from cra_lang.rl.presets import PRESETS
from cra_lang.rl.registry import (
    DEEP,
    FAMILIES,
    TABULAR,
    default_preset,
    get_algorithm,
    names,
)


def test_every_entry_has_a_family_and_a_description():
    for name, spec in registry.ALGORITHMS.items():
        assert spec.name == name and spec.family in FAMILIES and spec.description
        assert spec.variant is not None, name


def test_every_deep_algorithm_has_its_trainer_flags():
    for name in names(DEEP):
        flags = registry.deep_variant(name)
        assert flags.name == name and flags.counterfactuals in ("none", "states", "configs")
    with pytest.raises(ValueError, match="unknown deep algorithm"):
        registry.deep_variant("cql")


def test_tabular_variants_are_distinct():
    variants = [get_algorithm(n).variant for n in names(TABULAR)]
    assert len(set(variants)) == len(variants) == 12


def test_unknown_names():
    with pytest.raises(KeyError, match=r"unknown algorithm 'qll' \(did you mean 'ql'\?\)"):
        get_algorithm("qll")
    with pytest.raises(KeyError, match=r"unknown algorithm 'ddpg'"):
        get_algorithm("ddpg")  # SB3's DDPG is not offered: TD3 supersedes it
    assert {"sac", "c-sac", "td3", "c-td3"} <= set(names(DEEP))


def test_deep_entries_have_no_agent_factory():
    with pytest.raises(TypeError, match="trainer"):
        get_algorithm("dqn").factory(None, None, None, None, 0)


def test_default_presets_exist_and_match_the_family():
    cases = [(TABULAR, "OfficeWorld-v0", True, "thesis-officeworld"),
             (TABULAR, "OfficeWorldMail-v0", False, "thesis-officeworld"),
             (TABULAR, "LetterWorld-v0", True, "thesis-letterworld"),
             (TABULAR, "LetterWorldMarkov-v0", True, "thesis-letterworld"),
             # an env the thesis did not tune for (issue 30: A.1 solved FrozenLake 3/10 in
             # 100,000 steps, reward-machines 10/10 by 5,000)
             (TABULAR, "FrozenLake-v1", True, "reward-machines"),
             (TABULAR, "DoorCycles-Symbolic-v0", True, "reward-machines"),
             (DEEP, "PuckWorld-v0", True, "a3-sparse"),
             (DEEP, "PuckWorld-v0", False, "a4-dense")]
    for family, env, constant, expected in cases:
        name = default_preset(family, env, constant)
        assert name == expected and PRESETS[name].family == family


def test_every_choice_says_why():
    for family, env in ((TABULAR, "OfficeWorld-v0"), (TABULAR, "X-v0"), (DEEP, "X-v0")):
        choice = registry.choose_preset(family, env, True)
        assert choice.name == default_preset(family, env, True) and choice.why


def test_the_default_rule_in_words_names_the_presets_it_returns():
    for family in (TABULAR, DEEP):
        returned = {default_preset(family, env, c)
                    for env in ("OfficeWorld-v0", "LetterWorld-v0", "X-v0")
                    for c in (True, False)}
        assert all(name in registry.DEFAULT_PRESET_RULE[family] for name in returned)


def test_every_preset_covers_every_algorithm_of_its_family():
    for preset in PRESETS.values():
        for name in names(preset.family):
            preset.hyper(name)  # no KeyError


def test_missing_extra_names_the_pip_line(monkeypatch):
    from cra_lang.extras import missing_extra

    monkeypatch.setitem(__import__("sys").modules, "rich", None)
    msg = missing_extra(None, "rl", "cra train")
    assert msg is not None and "rich" in msg and "pip install 'cra-lang[rl]'" in msg
    monkeypatch.undo()
    assert missing_extra(None, "rl", "cra train") is None


def test_importing_the_registry_imports_no_learner():
    import subprocess
    import sys

    code = ("import sys, cra_lang.rl.registry; "
            "bad = [m for m in ('gymnasium', 'torch', 'cra_lang.rl.tabular.qlearning', "
            "'cra_lang.machine.machine') if m in sys.modules]; print(bad)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]"


# ------------------------------------------------------------------------ docs/training.md
def markdown_tables() -> dict[str, str]:
    """The tables docs/training.md shows, rendered from the registry and the presets."""
    from cra_lang.rl.presets import DEEP_SCHEMA, TABULAR_SCHEMA

    algos = ["| name | family | description |", "|---|---|---|"]
    algos += [f"| `{n}` | {s.family} | {s.description} |"
              for n, s in registry.ALGORITHMS.items()]
    presets = ["| preset | family | steps | eval every | eval episodes | description |",
               "|---|---|---|---|---|---|"]
    presets += [f"| `{n}` | {p.family} | {p.steps:,} | {p.eval_every:,} | {p.eval_episodes} | "
                f"{p.description} |" for n, p in PRESETS.items()]
    params = ["| hyperparameter | family | valid values | meaning |", "|---|---|---|---|"]
    for family, schema in ((TABULAR, TABULAR_SCHEMA), (DEEP, DEEP_SCHEMA)):
        params += [f"| `{n}` | {family} | {p.describe()} | {p.doc} |" for n, p in schema.items()]
    return {"algorithms": "\n".join(algos), "presets": "\n".join(presets),
            "hyperparameters": "\n".join(params)}


def test_docs_tables_are_the_registry():
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[2] / "docs" / "training.md").read_text()
    for name, table in markdown_tables().items():
        begin, end = f"<!-- table:{name} -->\n", f"\n<!-- /table:{name} -->"
        assert begin in doc and end in doc, name
        shown = doc.split(begin, 1)[1].split(end, 1)[0]
        assert shown == table, f"docs/training.md {name} table: regenerate with " \
                               f"`python -m tests.rl.test_registry`"


if __name__ == "__main__":  # print the tables for docs/training.md
    for _name, _table in markdown_tables().items():
        print(f"<!-- table:{_name} -->\n{_table}\n<!-- /table:{_name} -->\n")
