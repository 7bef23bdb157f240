"""The function-approximation benchmark: env steps/s of CDQN on PuckWorld, cra-lang vs pycrm.

Both sides run SB3's DQN with the same MLP (64, 64), batch size, β = 4 gradient steps per
train_freq = 4 env steps, learning_starts, and the same number of counterfactual transitions
per env step (33: our reachable live configurations of t1t2t3_sparse.cra; pycrm: 3 machine
states x 11 counter configurations).  What differs is what each library does around SB3:
labelling, machine stepping, counterfactual generation and buffer insertion.  The two tasks
are not the same machine (pycrm's example pays dense rewards), so before timing
`verify_equal_work` checks the settings that set the work per step (SB3 hyperparameters,
network, counterfactuals generated per step) are equal on the two built models.

pycrm side: `pycrm.agents.sb3.dqn.cdqn.CounterfactualDQN` (pyrewardmachines 1.1.1) on the
PuckWorld example in cra_lang.bench.pycrm_puckworld.  Needs the `deep` and `bench` extras.
"""

from __future__ import annotations

import cProfile
import io
import pstats
import time
from collections.abc import Callable
from typing import Any

from cra_lang.bench.common import BenchError, Say, environment, load_pycrm, quiet, spec_path
from cra_lang.bench.timing import Progress, interleaved_runs

COUNTERFACTUALS = 33
COMMON: dict[str, Any] = {
    "learning_rate": 1e-4, "learning_starts": 1000, "batch_size": 96, "train_freq": 4,
    "gradient_steps": 4, "target_update_interval": 10_000, "tau": 1.0,
    "exploration_fraction": 0.1, "exploration_final_eps": 0.01,
    "policy_kwargs": {"net_arch": [64, 64]}, "device": "cpu"}
NO_LEARNING_STARTS = 10**9  # --no-learning: learning never starts within the run


def work_settings(learning: bool) -> dict[str, Any]:
    """The SB3 settings both sides are built with (learning never starts without learning)."""
    return COMMON | ({} if learning else {"learning_starts": NO_LEARNING_STARTS})


def build_ours(steps: int, settings: dict[str, Any]) -> tuple[Any, int]:
    """Our CDQN (β = 4) on PuckWorld-v0 and the counterfactuals it generates per step."""
    from cra_lang import load_machine
    from cra_lang.rl.deep.dqn import build_dqn
    from cra_lang.rl.deep.variants import get_algo
    from cra_lang.rl.presets import deep_hyper

    machine = load_machine(spec_path("specs/puckworld/t1t2t3_sparse.cra"))
    preset = deep_hyper("a3-sparse", beta=4, **{k: settings[k] for k in (
        "learning_rate", "learning_starts", "train_freq", "target_update_interval", "tau",
        "exploration_fraction", "exploration_final_eps")}, batch_size=32, gradient_steps=1)
    model, gen_env = build_dqn(get_algo("cdqn"), machine, "PuckWorld-v0", preset, 0, steps)
    return model, len(gen_env.configs.live_ids())


def build_pycrm(steps: int, settings: dict[str, Any]) -> tuple[Any, int]:
    """pycrm's CounterfactualDQN on its PuckWorld and the counterfactuals it makes per step."""
    from stable_baselines3.common.vec_env import DummyVecEnv

    puck = load_pycrm("cra_lang.bench.pycrm_puckworld")
    from pycrm.agents.sb3.dqn.cdqn import CounterfactualDQN

    env = DummyVecEnv([puck.make_pycrm_env])
    model = CounterfactualDQN("MlpPolicy", env, buffer_size=steps * COUNTERFACTUALS + 1,
                              seed=0, **settings)
    cp = env.envs[0]
    obs, _ = cp.reset(seed=0)
    g = cp.to_ground_obs(obs)
    return model, len(cp.generate_counterfactual_experience(g, 0, g)[3])


def _work(model: Any, counterfactuals: int) -> dict[str, Any]:
    """What sets the work of one env step: SB3's settings, the network, the counterfactuals."""
    return {"batch_size": model.batch_size, "gradient_steps": model.gradient_steps,
            "train_freq": model.train_freq.frequency, "learning_starts": model.learning_starts,
            "target_update_interval": model.target_update_interval, "tau": model.tau,
            "net_arch": list(model.policy.net_arch), "device": str(model.device),
            "counterfactuals_per_step": counterfactuals}


def verify_equal_work(ours: tuple[Any, int], theirs: tuple[Any, int]) -> dict[str, Any]:
    """The shared work settings; BenchError naming every setting the two models differ in."""
    a, b = _work(*ours), _work(*theirs)
    differ = {k: (a[k], b[k]) for k in a if a[k] != b[k]}
    if differ:
        raise BenchError("the two CDQN models do not do the same work per step "
                         f"(ours, pycrm): {differ}")
    return a


def _learn_run(build: Callable[[int, dict], tuple[Any, int]], steps: int,
               settings: dict[str, Any]) -> Callable[[int], float]:
    def run(_round: int) -> float:
        model, _ = build(steps, settings)
        t0 = time.perf_counter()
        model.learn(steps)
        return (time.perf_counter() - t0) / steps
    return run


def profile(build: Callable[[int, dict], tuple[Any, int]], steps: int,
            settings: dict[str, Any], top: int = 14) -> str:
    """cProfile of one `learn(steps)`: where each side's time goes."""
    model, _ = build(steps, settings)
    prof = cProfile.Profile()
    prof.enable()
    model.learn(steps)
    prof.disable()
    s = io.StringIO()
    pstats.Stats(prof, stream=s).sort_stats("tottime").print_stats(top)
    return s.getvalue()


def run_benchmark(repeats: int = 2, steps: int = 4000, learning: bool = True,
                  with_profile: bool = False, say: Say = quiet,
                  on_round: Progress | None = None) -> dict[str, object]:
    """Verify equal work, then time `learn(steps)` of both sides; a JSON-ready dict."""
    if repeats < 1 or steps < 1:
        raise BenchError("--repeats and --steps must be >= 1")
    import torch

    torch.set_num_threads(1)
    settings = work_settings(learning)
    say("cdqn: verifying both sides do the same work")
    work = verify_equal_work(build_ours(steps, settings), build_pycrm(steps, settings))
    if work["counterfactuals_per_step"] != COUNTERFACTUALS:
        raise BenchError(f"expected {COUNTERFACTUALS} counterfactuals per step, got "
                         f"{work['counterfactuals_per_step']}")
    say("cdqn: timing")
    t = interleaved_runs({"ours": _learn_run(build_ours, steps, settings),
                          "pycrm": _learn_run(build_pycrm, steps, settings)},
                         repeats, on_round)
    o, p = t["ours"], t["pycrm"]
    result: dict[str, Any] = {
        "benchmark": "cdqn", "steps": steps, "repeats": repeats, "no_learning": not learning,
        "verified": work, "ours": [1 / s for s in o.samples], "pycrm": [1 / s for s in p.samples],
        "ours_steps_per_s": o.rate, "pycrm_steps_per_s": p.rate, "ratio": p.median / o.median,
        **{k: v for k, v in settings.items() if k != "policy_kwargs"},
        "environment": environment()}
    if with_profile:
        say("cdqn: profiling")
        result["profile_ours"] = profile(build_ours, steps, settings)
        result["profile_pycrm"] = profile(build_pycrm, steps, settings)
    return result


def format_report(res: dict[str, Any]) -> str:
    """Both sides' env steps/s (every round) and the ratio of the medians."""
    v = res["verified"]
    lines = [f"cdqn benchmark: {res['steps']} env steps per run"
             f"{' (no learning)' if res['no_learning'] else ''}, median of {res['repeats']} "
             f"interleaved rounds",
             f"verified equal work: batch {v['batch_size']}, {v['gradient_steps']} gradient "
             f"steps per {v['train_freq']} env steps, net {v['net_arch']}, "
             f"{v['counterfactuals_per_step']} counterfactuals per step",
             f"cra-lang CDQN: {res['ours_steps_per_s']:.0f} env steps/s  (runs: "
             f"{', '.join(f'{x:.0f}' for x in res['ours'])})",
             f"pycrm    CDQN: {res['pycrm_steps_per_s']:.0f} env steps/s  (runs: "
             f"{', '.join(f'{x:.0f}' for x in res['pycrm'])})",
             f"ratio: {res['ratio']:.2f}x"]
    for side in ("ours", "pycrm"):
        if f"profile_{side}" in res:
            lines.append(res[f"profile_{side}"])
    return "\n".join(lines)
