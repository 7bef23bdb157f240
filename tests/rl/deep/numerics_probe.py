"""A few deep lockstep runs in a fresh process, each seed's end state hashed (test_numerics).

`python -m tests.rl.deep.numerics_probe` prints one JSON object: the numerics that took effect
and, per (algorithm, batch), a hash per seed of its final networks (online, target, the option
layer's, SAC's actor, critics and temperature) and its greedy-evaluation curve.  The parent
test runs it under forced instruction sets and compares: a seed's hash must not depend on the
batch (always), nor on the instruction sets (in the portable mode).
"""

from __future__ import annotations

import hashlib
import json
import sys
from typing import Any

BATCHES = ((0, 1, 2), (1,))  # seed 1 in a batch of three, and alone


def _cases() -> list[tuple[str, Any]]:
    from tests.rl.deep.puck_config import SPARSE
    from tests.rl.deep.puck_config import config as puck
    from tests.rl.deep.test_lockstep_sac import config as sac

    small = {"learning_starts": 40, "train_freq": 2, "target_update_interval": 30}
    return [("cdqn", puck("cdqn", SPARSE, 200, **small)),
            ("hcra-dqn", puck("hcra-dqn", SPARSE, 200, max_steps=60, **small)),
            ("c-sac", sac("c-sac", 160, learning_starts=40))]


def _tensors(agent: Any) -> list[Any]:
    """Every per-seed tensor of a trained agent, first axis a multiple of K."""
    out = []
    for owner in (getattr(agent, "q", None), getattr(getattr(agent, "high", None), "q", None)):
        if owner is not None:
            out += [owner.params, owner.target]
    sac = getattr(agent, "sac", None)
    if sac is not None:
        out += [sac.actor.detach(), sac.critic.detach(), sac.critic_target, sac.log_alpha]
    return out


def seed_hashes(agent: Any, evals: list, keys: tuple[str, ...] = ("return", "success")
                ) -> dict[str, str]:
    """{seed: hash of its final tensors and of `keys` of its greedy evaluations}."""
    k = len(agent.seeds)
    rows = [t.detach().reshape(k, -1).cpu().contiguous() for t in _tensors(agent)]
    out = {}
    for i, seed in enumerate(agent.seeds):
        h = hashlib.sha256()
        for r in rows:
            h.update(r[i].numpy().tobytes())
        for t, e in evals:
            h.update(repr((t, *(float(e[key][i]) for key in keys))).encode())
        out[str(seed)] = h.hexdigest()[:16]
    return out


def main(argv: list[str]) -> int:
    import torch

    from cra_lang.rl.deep.lockstep import build, run
    from cra_lang.rl.deep.numerics import ensure

    torch.set_num_threads(1)
    got = ensure()
    wanted = set(argv)
    result: dict[str, Any] = {"numerics": got.describe(), "runs": {}}
    for algo, cfg in _cases():
        if wanted and algo not in wanted:
            continue
        for seeds in BATCHES:
            agent = build(cfg, algo, list(seeds), torch.device("cpu"))
            evals, _, _ = run(agent, cfg.eval_every, cfg.eval_episodes)
            result["runs"][f"{algo}/{len(seeds)}"] = seed_hashes(agent, evals)
    print(json.dumps(result))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
