"""How much memory a deep lockstep seed needs, without importing torch (chunk planning).

The replay buffer dominates: `replay.StackedReplay` keeps per env step the ground observation
pair and per counterfactual row the machine parts, reward and terminal flag.
"""

from __future__ import annotations

from typing import Any

from cra_lang.rl.presets import DeepHyper
from cra_lang.rl.registry import deep_variant


def rows_per_step(algo: str, machine: Any, env_id: str, env_kwargs: dict[str, Any]) -> int:
    """Counterfactual rows one env step adds for `algo` (the SB3 path's `rows_per_step`)."""
    from cra_lang.machine.counterfactual import configuration_set

    a = deep_variant(algo)
    if a.hierarchical:
        return option_rows_per_step(a.counterfactuals, machine)
    if a.counterfactuals == "none":
        return 1
    if a.counterfactuals == "states":
        return max(1, int((~machine.terminal).sum()))
    return max(1, len(configuration_set(machine, "reachable-or-seen").live_ids()))


def option_rows_per_step(over: str, machine: Any) -> int:
    """HCRA-DQN / HRM-DQN: one row per option of every live node (`OptionSpace.rows_per_step`).

    Options leave live nodes only, so this is the number of options.
    """
    import numpy as np

    from cra_lang.machine.counterfactual import configuration_set
    from cra_lang.rl.options import configuration_options, state_options

    if over == "configs":
        cfg = configuration_set(machine, "reachable-or-seen")
        src = configuration_options(machine, cfg.states, cfg.counters, np.arange(len(cfg)),
                                    cfg.ids_of)[0]
    else:
        src = state_options(machine)[0]
    return max(1, int(src.size))


def step_bytes(rows: int, ground_dim: int, n_counters: int, discounts: bool = False) -> int:
    """Bytes of one stored env step (a decision, with action repeat) of one seed
    (`replay.StackedReplay`'s columns; `discounts`: rows spanning several env steps)."""
    rd = 4 * (4 if discounts else 3)
    return 2 * 4 * ground_dim + 8 + rows * (2 * 8 + 2 * 2 * n_counters + rd)


def buffer_bytes_per_seed(config: Any, algo: str) -> int:
    """Upper bound on one seed's replay buffer under an `ExperimentConfig`."""
    from cra_lang.api import compile as compile_spec
    from cra_lang.api import load
    from cra_lang.envs.vector_box import ground_dim

    machine = compile_spec(load(config.spec_text, file=config.spec_path,
                                params=getattr(config, "params", None)))
    a = deep_variant(algo)
    hyper = DeepHyper(**config.hypers[algo])
    rows = rows_per_step(algo, machine, config.env_id, config.env_kwargs)
    u = max(1, int((~machine.terminal).sum())) if a.scale else 1
    steps = min(config.steps, hyper.buffer_size * u // rows + 1)
    g = ground_dim(config.env_id, config.env_kwargs) or 1
    total = steps * step_bytes(rows, g, machine.num_counters, hyper.segments)
    if a.hierarchical:  # the policy over options' SMDP ring (`lockstep_options.SMDPReplay`)
        smdp = min(config.steps, hyper.buffer_size * u) + 1
        total += smdp * (2 * 4 * g + 2 * 8 * (1 + machine.num_counters) + 8 + 4 + 4)
    return total


__all__ = ["buffer_bytes_per_seed", "option_rows_per_step", "rows_per_step", "step_bytes"]
