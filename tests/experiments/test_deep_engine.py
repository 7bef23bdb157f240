"""The deep lockstep trainer as the experiments' lockstep engine: planning, checks, chunking."""

from __future__ import annotations

from pathlib import Path

import pytest

from cra_lang.experiments.backends import plan_units, run_unit
from cra_lang.experiments.config import ExperimentConfig, ExperimentError
from cra_lang.experiments.run import deep_lockstep, uses_lockstep, validate
from cra_lang.rl.presets import deep_hyper

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "specs" / "puckworld" / "t1t2t3_dense.cra"
TIMING = ("wall_time", "steps_per_second")


def puck(algos=("cdqn",), seeds=3, steps=150, engine="auto", device="cpu") -> ExperimentConfig:
    h = deep_hyper("smoke", learning_starts=40, train_freq=2, target_update_interval=30)
    hyper = {**h.to_dict(), "net_arch": [16, 16]}
    return ExperimentConfig(str(SPEC), SPEC.read_text(), "PuckWorld-v0", tuple(algos), "smoke",
                            {a: dict(hyper) for a in algos}, steps, seeds, eval_every=75,
                            eval_episodes=2, env_kwargs={"max_steps": 60}, engine=engine,
                            device=device)


def test_discrete_deep_algorithms_run_in_lockstep_process_engine_does_not() -> None:
    config = puck(("cdqn", "dqn", "hcra-dqn", "hrm-dqn"), seeds=4)
    assert all(uses_lockstep(config, a, False) for a in config.algos)
    assert not uses_lockstep(puck(engine="process"), "cdqn", False)
    assert not uses_lockstep(puck(("hcra-dqn",), engine="process"), "hcra-dqn", False)
    units = plan_units(config, [(a, s) for a in config.algos for s in range(4)], workers=2)
    assert all(u.lockstep for u in units)
    assert {u.algo for u in units} == set(config.algos)
    assert all(len(u.seeds) == 2 for u in units)  # 4 seeds over 2 workers


def test_engine_lockstep_takes_the_hierarchical_ones() -> None:
    pytest.importorskip("stable_baselines3")
    validate(puck(("hcra-dqn", "hrm-dqn"), engine="lockstep"))


def test_device_is_checked_before_any_run(monkeypatch: pytest.MonkeyPatch) -> None:
    torch = pytest.importorskip("torch")
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    with pytest.raises(ExperimentError, match="--device cuda"):
        validate(puck(device="cuda"))
    with pytest.raises(ExperimentError, match="unknown device"):
        validate(puck(device="tpu"))


def test_device_is_not_part_of_the_identity() -> None:
    assert puck(device="cpu").identity() == puck(device="cuda").identity()


@pytest.mark.slow
def test_chunking_does_not_change_curves() -> None:
    pytest.importorskip("stable_baselines3")
    from cra_lang.experiments.backends import Unit

    config = puck(("cdqn+rs",))
    three = run_unit(config, Unit("cdqn+rs", (0, 1, 2), True), None)
    alone = run_unit(config, Unit("cdqn+rs", (1,), True), None)
    strip = [{k: v for k, v in c.items() if k not in TIMING and k != "agent"}
             for c in (three[1], alone[0])]
    assert strip[0] == strip[1]
    assert three[1]["agent"]["engine"] == "lockstep" and three[1]["agent"]["batch"] == 3
    assert three[0]["eval_return"] != three[1]["eval_return"]
    assert three[1]["steps"] == [0, 75, 150] and three[1]["family"] == "deep"


def test_the_engine_asks_the_trainers_own_table() -> None:
    """One table decides (cra_lang/envs/vector_box.py): the engine and the trainer agree."""
    pytest.importorskip("torch")
    from cra_lang.rl.deep.lockstep import supports

    door = {"env": "DoorCycles-Flat-v0", "labels": "cra_lang.envs.minigrid_tasks:labels",
            "propositions": ["n1", "n2", "n3", "opened", "closed", "goal"], "exclusive": True}
    cases = [("cdqn", "PuckWorld-v0", None), ("hrm-dqn", "PuckWorld-v0", None),
             ("cdqn", "OfficeWorld-v0", None), ("dqn", "LabelledGym-v0", door),
             ("cdqn", "DoorCycles-Flat-v0", None)]
    for algo, env_id, kwargs in cases:
        assert deep_lockstep(algo, env_id, kwargs) == supports(algo, env_id, kwargs)
    assert deep_lockstep("cdqn", "PuckWorld-v0") and not deep_lockstep("cdqn", "OfficeWorld-v0")


@pytest.mark.slow
def test_deciding_the_engine_imports_no_torch() -> None:
    import subprocess
    import sys

    code = ("import sys; from cra_lang.experiments.run import deep_lockstep; "
            "assert deep_lockstep('cdqn', 'PuckWorld-v0'); "
            "assert not deep_lockstep('cdqn', 'OfficeWorld-v0'); "
            "assert 'torch' not in sys.modules, 'torch imported'")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)
