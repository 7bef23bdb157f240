"""Units of work: lockstep chunks for tabular algorithms, whose results do not depend on
how the seeds were chunked or scheduled (issue 11)."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import pytest

from cra_lang.experiments.backends import Unit, plan_units, run_experiment, run_unit
from cra_lang.experiments.config import ExperimentConfig, ExperimentError
from cra_lang.rl.presets import get_preset

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "specs" / "letterworld" / "anbcn.cra"
TIMING = ("wall", "wall_time", "steps_per_second")


def letterworld(algos=("cql",), seeds=4, steps=3000, engine="auto") -> ExperimentConfig:
    preset = get_preset("thesis-letterworld")
    return ExperimentConfig(str(SPEC), SPEC.read_text(), "LetterWorld-v0", tuple(algos),
                            preset.name, {a: preset.hyper(a).to_dict() for a in algos}, steps,
                            seeds, eval_every=1000, eval_episodes=3, engine=engine)


def _curves(out: Path, algo: str) -> dict[int, dict]:
    return {int(p.stem.split("_")[1]): {k: v for k, v in json.loads(p.read_text()).items()
                                        if k not in TIMING}
            for p in (out / algo).glob("seed_*.json")}


def test_tabular_seeds_are_chunked_per_worker_and_deep_ones_are_not():
    config = letterworld(("cql", "ql"), seeds=5)
    todo = [(a, s) for a in config.algos for s in config.run_seeds()]
    units = plan_units(config, todo, workers=2)
    assert [(u.algo, u.seeds, u.lockstep) for u in units] == [
        ("cql", (0, 1, 2), True), ("cql", (3, 4), True),
        ("ql", (0, 1, 2), True), ("ql", (3, 4), True)]
    process = plan_units(replace(config, engine="process"), todo, workers=2)
    assert all(len(u.seeds) == 1 and not u.lockstep for u in process) and len(process) == 10


@pytest.mark.slow
def test_a_loose_memory_bound_keeps_the_chunk_and_the_engine_checks_growth():
    # OfficeWorldMail's counters make the reachable set within 1,000 steps huge (a loose
    # bound: runs meet a few hundred configurations); the 100 seeds stay one chunk per worker
    mail = ROOT / "specs" / "officeworld" / "mail_coffee.cra"
    preset = get_preset("thesis-officeworld")
    config = ExperimentConfig(str(mail), mail.read_text(), "OfficeWorldMail-v0", ("cql",),
                              preset.name, {"cql": preset.hyper("cql").to_dict()}, 50, 100,
                              eval_every=50, eval_episodes=1, engine="auto")
    units = plan_units(config, [("cql", s) for s in range(100)], workers=2)
    assert [len(u.seeds) for u in units] == [50, 50] and units[0].memory_budget > 0
    tiny = Unit("cql", (0, 1, 2), True, memory_budget=50_000)
    with pytest.raises(ExperimentError, match=r"cql seeds 0-2 \(x3\): the Q tables of 3 seeds"):
        run_unit(config, tiny, None)


def test_one_crm_seed_over_the_share_is_refused_before_anything_with_what_works(
        tmp_path, monkeypatch):
    """Issue 30, item 7: the emulating RM's size is known before the first step, so a seed
    that cannot fit stops there, offering fewer workers, float32 and rm_horizon -- not "more
    --workers" (which shrinks the share as fast as the chunk)."""
    from cra_lang.experiments import backends
    from cra_lang.rl.tabular.lockstep import memory_model
    from cra_lang.rl.tabular.lockstep_tables import memory_text

    config = letterworld(("crm",), seeds=2)
    model = memory_model(config, "crm")
    one = model.fixed + model.per_seed
    # a machine on which one seed fits one worker's share, not each of two workers' shares
    monkeypatch.setattr(backends, "_physical_memory", lambda: int(one / backends.MEMORY_SHARE
                                                                  * 1.98))
    with pytest.raises(ExperimentError) as err:
        run_experiment(config, tmp_path / "o", workers=2, show_progress=False)
    msg = str(err.value)
    assert msg.startswith(f"crm: one seed's Q tables need {memory_text(one)} "
                          f"({model.configurations - 1:,} configurations of the emulating "
                          f"reward machine at horizon {model.horizon}), over the")
    assert "each of 2 worker(s); run with --workers 1 (a " in msg
    assert "--set q_dtype=float32" in msg and "--set rm_horizon=N, N < " in msg
    assert "more --workers" not in msg
    assert not (tmp_path / "o").exists()  # nothing written
    assert backends.memory_models(config, 1)["crm"] == model  # one worker: it fits


def test_float32_q_is_refused_where_the_process_engine_would_ignore_it():
    config = letterworld(("cql",), seeds=2, engine="process")
    h = {"cql": {**config.hypers["cql"], "q_dtype": "float32"}}
    with pytest.raises(ExperimentError, match="q_dtype=float32 needs the lockstep engine"):
        plan_units(replace(config, hypers=h), [("cql", 0)], workers=1)
    assert plan_units(replace(config, hypers=h, engine="auto"), [("cql", 0)], workers=1)


@pytest.mark.slow
def test_curves_do_not_depend_on_the_chunking(tmp_path):
    config = letterworld(seeds=4)
    run_experiment(config, tmp_path / "one", workers=1, show_progress=False)  # one chunk of 4
    run_experiment(config, tmp_path / "two", workers=2, show_progress=False)  # two chunks of 2
    alone = replace(config, seeds=1, base_seed=2)  # seed 2 by itself
    run_experiment(alone, tmp_path / "alone", workers=1, show_progress=False)
    one, two = _curves(tmp_path / "one", "cql"), _curves(tmp_path / "two", "cql")
    assert sorted(one) == [0, 1, 2, 3] and one == two
    assert _curves(tmp_path / "alone", "cql")[2] == one[2]
    assert one[0]["agent"]["engine"] == "lockstep" and one[0]["final_success"] == 1.0


def test_lockstep_refuses_what_it_cannot_run(tmp_path):
    puck = ROOT / "specs" / "puckworld" / "t1t2t3_dense.cra"
    config = replace(letterworld(engine="lockstep"), spec_path=str(puck),
                     spec_text=puck.read_text(), env_id="PuckWorld-v0")
    with pytest.raises(ExperimentError):
        run_experiment(config, tmp_path / "x", show_progress=False)
    with pytest.raises(ExperimentError, match="unknown engine"):
        run_experiment(letterworld(engine="fast"), tmp_path / "y", show_progress=False)
