"""The fixed grid whose curves pin behaviour across refactors (issue 9).

Every tabular algorithm on LetterWorld and on one OfficeWorld task (2 seeds x 20,000 steps) and
every deep algorithm on the press-three toy with the smoke preset (1 seed).  `python -m
tests.regression.grid` rewrites the golden file; the test regenerates the curves and compares.
Timing fields are excluded: they are the only part of a curve that may differ between runs.
"""

from __future__ import annotations

import json
import sys
from dataclasses import asdict
from pathlib import Path
from typing import Any

GOLDEN = Path(__file__).parent / "curves.json"
ROOT = Path(__file__).resolve().parents[2]
TIMING = ("wall", "wall_time", "steps_per_second")
TABULAR = ("ql", "cql", "crm", "hcra", "hrm", "ql+rs", "cql+rs", "crm+rs", "hcra+rs", "hrm+rs")
DEEP = ("dqn", "crm-dqn", "cdqn", "cdqn+rs", "crm-dqn+rs", "hcra-dqn", "hrm-dqn")
CASES = (
    # (name, spec, env, preset, algos, steps, seeds, eval_every, eval_episodes)
    ("letterworld", "specs/letterworld/anbcn.cra", "LetterWorld-v0", "thesis-letterworld",
     TABULAR, 20_000, 2, 2_000, 5),
    ("officeworld-t1", "specs/officeworld/rm_t1_coffee.cra", "OfficeWorld-v0", "reward-machines",
     TABULAR, 20_000, 2, 2_000, 3),
    ("deep-smoke", None, "PressToy-v0", "smoke", DEEP, 1_200, 1, 400, 3),
)


def _config(case: tuple) -> Any:
    from cra_lang.experiments.config import ExperimentConfig

    _name, spec, env, preset, algos, steps, seeds, every, episodes = case
    if spec is None:
        from tests.rl.deep import toy

        text, path = toy.SPEC, "press3.cra"
        from cra_lang.rl.presets import deep_hyper

        hypers = {a: asdict(deep_hyper(preset)) for a in algos}
    else:
        text, path = (ROOT / spec).read_text(encoding="utf-8"), spec
        from cra_lang.rl.presets import get_preset

        p = get_preset(preset)
        hypers = {a: p.hyper(a).to_dict() for a in algos}
    return ExperimentConfig(spec_path=path, spec_text=text, env_id=env, algos=algos,
                            preset=preset, hypers=hypers, steps=steps, seeds=seeds,
                            eval_every=every, eval_episodes=episodes)


def strip(curve: dict[str, Any]) -> dict[str, Any]:
    """A curve without its timing fields and the host's numerics report (JSON round-tripped,
    as stored): what the CPU is called is not part of the curve."""
    out = {k: v for k, v in curve.items() if k not in TIMING}
    if isinstance(out.get("agent"), dict):
        out["agent"] = {k: v for k, v in out["agent"].items() if k != "numerics"}
    return json.loads(json.dumps(out))


def generate() -> dict[str, Any]:
    import cra_lang.envs  # noqa: F401  (registers the environments)
    from cra_lang.experiments.run import train_run
    from tests.rl.deep import toy  # noqa: F401  (registers the toy)

    out: dict[str, Any] = {}
    for case in CASES:
        config = _config(case)
        for algo in config.algos:
            for seed in config.run_seeds():
                out[f"{case[0]}/{algo}/{seed}"] = strip(train_run(config, algo, seed))
    return out


if __name__ == "__main__":
    GOLDEN.write_text(json.dumps(generate(), indent=0, sort_keys=True) + "\n")
    print(f"wrote {GOLDEN}", file=sys.stderr)
