"""Small deep runs of both trainers in a fresh process, each seed's end state hashed.

`python -m tests.rl.deep.levers_probe [--explicit]` prints one JSON object: per case, a hash
of each seed's final networks and greedy-evaluation curve (the deep lockstep trainer) or of the
SB3 model's parameters and curve (the SB3 path).  `test_levers_pinned` runs it in the portable
numerics mode (the same bits on every x86-64 CPU with AVX2, docs/reproducibility.md) and
compares with `levers_pinned.json`, written from the code before the learner levers existed
(issue 29): so action repeat 1, n-step 1 and the scaled counter encoding are pinned to train
exactly what the trainers trained before.  `--explicit` writes those defaults into every
config (`action_repeat=1`, `n_step=1`, `counter_encoding=scaled`) instead of leaving them
out, which must not change a hash either.
"""

from __future__ import annotations

import hashlib
import json
import sys
from dataclasses import fields, replace
from pathlib import Path
from types import SimpleNamespace
from typing import Any

from tests.rl.deep.numerics_probe import seed_hashes

LEVERS = {"action_repeat": 1, "n_step": 1, "counter_encoding": "scaled"}


def _with_levers(hyper: dict[str, Any], explicit: bool) -> dict[str, Any]:
    """`hyper` with the levers' defaults written in (when they exist and `explicit`)."""
    from cra_lang.rl.presets import DeepHyper

    names = {f.name for f in fields(DeepHyper)}
    if explicit:
        hyper = {**hyper, **{k: v for k, v in LEVERS.items() if k in names}}
    return hyper


def _lockstep_cases(explicit: bool) -> list[tuple[str, str, Any, tuple[int, ...]]]:
    from tests.rl.deep import toy
    from tests.rl.deep.puck_config import DENSE, SPARSE
    from tests.rl.deep.puck_config import config as puck

    small = {"learning_starts": 40, "train_freq": 2, "target_update_interval": 30}
    cases = [("lockstep/cdqn/sparse", "cdqn", puck("cdqn", SPARSE, 200, **small), (0, 1)),
             ("lockstep/crm-dqn/dense", "crm-dqn", puck("crm-dqn", DENSE, 200, **small), (0,)),
             ("lockstep/dqn/dense", "dqn", puck("dqn", DENSE, 200, **small), (0,)),
             ("lockstep/cdqn+rs/dense", "cdqn+rs", puck("cdqn+rs", DENSE, 200, **small), (1,)),
             ("lockstep/hcra-dqn/sparse", "hcra-dqn",
              puck("hcra-dqn", SPARSE, 200, max_steps=60, **small), (0,))]
    for algo in ("cdqn", "dqn", "crm-dqn"):
        cfg = puck(algo, SPARSE, 300, **small)
        toy_cfg = SimpleNamespace(**{**vars(cfg), "spec_text": toy.SPEC, "spec_path": "press3.cra",
                                     "env_id": toy.ENV_ID, "env_kwargs": {}})
        cases.append((f"lockstep/{algo}/press3", algo, toy_cfg, (0,)))
    for _, algo, cfg, _ in cases:
        cfg.hypers[algo] = _with_levers(cfg.hypers[algo], explicit)
    return cases


def _sb3_cases(explicit: bool) -> list[tuple[str, str, str, str, dict[str, Any], int]]:
    from tests.rl.deep import toy
    from tests.rl.deep.puck_config import SPARSE

    press = {"learning_starts": 100, "train_freq": 2, "target_update_interval": 50,
             "eval_every": 200, "eval_episodes": 2}
    cases = [(f"sb3/{algo}/press3", algo, toy.SPEC, toy.ENV_ID, {}, 400)
             for algo in ("cdqn", "crm-dqn", "dqn", "hcra-dqn")]
    cases.append(("sb3/cdqn/sparse", "cdqn", Path(SPARSE).read_text(), "PuckWorld-v0",
                  {"max_steps": 60}, 200))
    return [(name, algo, spec, env, kw, steps, _with_levers(press, explicit))
            for name, algo, spec, env, kw, steps in cases]


def main(argv: list[str]) -> int:
    import torch

    from cra_lang import load_machine
    from cra_lang.rl.deep.lockstep import build, run
    from cra_lang.rl.deep.numerics import ensure
    from cra_lang.rl.deep.train import build as build_sb3
    from cra_lang.rl.deep.train import learn
    from cra_lang.rl.presets import deep_hyper
    from cra_lang.rl.registry import deep_variant

    explicit = "--explicit" in argv
    torch.set_num_threads(1)
    got = ensure()
    result: dict[str, Any] = {"numerics": got.describe(), "runs": {}}
    for name, algo, cfg, seeds in _lockstep_cases(explicit):
        agent = build(cfg, algo, list(seeds), torch.device("cpu"))
        evals, _, _ = run(agent, cfg.eval_every, cfg.eval_episodes)
        result["runs"][name] = seed_hashes(agent, evals, keys=("return", "success", "progress"))
    for name, algo, spec, env_id, kw, steps, hyper in _sb3_cases(explicit):
        preset = replace(deep_hyper("smoke"), **hyper)
        model, evaluate, callbacks = build_sb3(deep_variant(algo), load_machine(spec), env_id,
                                               preset, 0, steps, 1, kw)
        record, _, _ = learn(model, evaluate, callbacks, steps, preset.eval_every)
        h = hashlib.sha256()
        for key, value in sorted(model.policy.state_dict().items()):
            h.update(key.encode())
            h.update(value.detach().cpu().contiguous().numpy().tobytes())
        h.update(repr(record).encode())
        result["runs"][name] = {"0": h.hexdigest()[:16]}
    print(json.dumps(result, indent=1, sort_keys=True))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
