"""The product-MDP benchmark: wrapped steps/s and counterfactual experiences/s vs pycrm 1.1.1.

pycrm's side is its LetterWorld example around the one machine port
(cra_lang.bench.pycrm_letterworld); ours is specs/letterworld/anbcn.cra on `LetterWorld-v0`
through `CRAEnv` (and the four OfficeWorld RM specs, ours only: pycrm has no OfficeWorld).
The two ground envs are each library's own, so they are not compared step for step; the
machine layer is.  Before timing, `verify_letterworld` walks pycrm's cross product at random
and checks, on every step, that our machine reading the label pycrm's labelling function gave
reaches the same state, counters, reward and termination, and that our counterfactual outcomes
over pycrm's 12 configurations equal the experiences pycrm generates.

Timed, in interleaved rounds (cra_lang.bench.timing.interleaved_runs):
  * wrapped steps/s: seeded random actions through `env.step`, resets included;
  * counterfactual experiences/s over recorded ground transitions, for three configuration
    sets on our side: pycrm's 12 (fixed), the configurations seen so far, and every
    configuration reachable within the spec's horizon.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from types import ModuleType
from typing import Any

import numpy as np

from cra_lang.bench.common import BenchError, Say, environment, load_pycrm, quiet, spec_path
from cra_lang.bench.machine import Pair, make_pair
from cra_lang.bench.timing import Progress, Timing, interleaved_runs
from cra_lang.machine.counterfactual import SeenConfigurations, counterfactual_outcomes
from cra_lang.machine.machine import Machine

OFFICE_SPECS = ("rm_t1_coffee", "rm_t2_mail", "rm_t3_coffee_mail", "rm_t4_patrol")


def load_letterworld() -> tuple[ModuleType, Pair]:
    """pycrm's LetterWorld module and the verified (ours, pycrm) machine pair."""
    return load_pycrm("cra_lang.bench.pycrm_letterworld"), make_pair()


def pycrm_like_set(machine: Machine) -> SeenConfigurations:
    """The 12 configurations pycrm ranges over (u0/u1 x n = 0..5), fixed."""
    configs = SeenConfigurations(machine, add_successors=False)
    u = np.repeat([machine.state_index("u0"), machine.state_index("u1")], 6)
    configs.observe(u, np.tile(np.arange(6), 2).reshape(-1, 1))
    return configs


def ours_env(machine: Machine, env_id: str = "LetterWorld-v0", **kw: Any) -> Any:
    """`CRAEnv` over the raw registered env (no gym.make checker wrappers, as pycrm's)."""
    import gymnasium as gym

    import cra_lang.envs  # noqa: F401  (registers the envs)
    from cra_lang.rl.product import CRAEnv

    return CRAEnv(gym.make(env_id).unwrapped, machine, **kw)


# ------------------------------------------------------------------------------ verification
def _cf_pycrm(cp: Any, g: Any, a: int, g2: Any) -> list[tuple]:
    obs, _, nxt, rew, done, _ = cp.generate_counterfactual_experience(g, a, g2)
    return sorted((int(o[3]), int(o[4]), int(n[3]), int(n[4]), float(r), bool(d))
                  for o, n, r, d in zip(obs, nxt, rew, done, strict=True))


def _cf_ours(pair: Pair, configs: SeenConfigurations, label: int) -> list[tuple]:
    out = counterfactual_outcomes(pair.ours, configs, label)
    sm = pair.state_map
    return sorted((sm[int(u)], int(c[0]), sm[int(nu)], int(nc[0]), float(r), bool(t))
                  for u, c, nu, nc, r, t in zip(out.states, out.counters, out.next_states,
                                                out.next_counters, out.rewards, out.terminal,
                                                strict=True))


def verify_letterworld(lw: ModuleType, pair: Pair, steps: int, seed: int) -> dict[str, int]:
    """Walk pycrm's cross product at random; BenchError at the first step the sides differ."""
    m = pair.ours
    cp = lw.make_cross_product(type(pair.theirs)())
    configs = pycrm_like_set(m)
    np.random.seed(seed)  # pycrm's ground env draws from the global generator
    actions = np.random.default_rng(seed).integers(4, size=steps).tolist()
    obs, _ = cp.reset(seed=seed)
    u, c = m.initial()
    n_exp, labels = 0, set()
    for t, a in enumerate(actions):
        nobs, r, term, trunc, _ = cp.step(a)
        g, g2 = cp.to_ground_obs(obs), cp.to_ground_obs(nobs)
        label = m.label_index(sorted(p.name for p in cp.lf(g, a, g2)))
        nu, nc, nr = m.step(u, c, label)
        ours = (pair.state_map[nu], nc, nr, bool(m.terminal[nu]))
        theirs = (cp.u, tuple(int(x) for x in cp.c), float(r), bool(term))
        if ours != theirs:
            raise BenchError(f"LetterWorld step {t}: from ({m.states[u]}, {c}) on "
                             f"{m.alphabet.format(label)} ours gives {ours}, pycrm {theirs}")
        cf_ours, cf_theirs = _cf_ours(pair, configs, label), _cf_pycrm(cp, g, a, g2)
        if cf_ours != cf_theirs:
            raise BenchError(f"LetterWorld step {t}: counterfactual experiences differ on "
                             f"{m.alphabet.format(label)}: ours {cf_ours}, pycrm {cf_theirs}")
        n_exp += len(cf_ours)
        labels.add(label)
        obs, u, c = nobs, nu, nc
        if term or trunc:
            obs, _ = cp.reset()
            u, c = m.initial()
    return {"letterworld_steps": steps, "counterfactual_experiences": n_exp,
            "distinct_labels": len(labels)}


# ----------------------------------------------------------------------------------- runs
def step_loop(env: Any, steps: int, seed: int) -> float:
    """Seconds per step of seeded random actions through `env`, resetting on episode end."""
    np.random.seed(seed)
    actions = np.random.default_rng(seed).integers(env.action_space.n, size=steps).tolist()
    env.reset(seed=seed)
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return (time.perf_counter() - t0) / steps


def record(env: Any, steps: int, seed: int) -> list[tuple]:
    """(obs, action, next_obs, info) of a seeded random walk (pycrm: ground obs, info {})."""
    np.random.seed(seed)
    rng = np.random.default_rng(seed)
    out = []
    obs, _ = env.reset(seed=seed)
    for a in rng.integers(env.action_space.n, size=steps).tolist():
        nobs, _, term, trunc, info = env.step(a)
        out.append((obs, a, nobs, info))
        obs = nobs
        if term or trunc:
            obs, _ = env.reset()
    return out


def _cf_run(make: Callable[[], Any], transitions: int, per_step: dict[str, float], key: str,
            pycrm: bool) -> Callable[[int], float]:
    """A run: record `transitions` ground steps (untimed), then time their counterfactuals."""
    def run(_round: int) -> float:
        env = make()
        trans = record(env, transitions, 0)
        if pycrm:
            trans = [(env.to_ground_obs(o), a, env.to_ground_obs(o2), {})
                     for o, a, o2, _ in trans]
            gen = env.generate_counterfactual_experience
            t0 = time.perf_counter()
            n = sum(len(gen(g, a, g2)[3]) for g, a, g2, _ in trans)
        else:
            cf = env.counterfactual_experience
            t0 = time.perf_counter()
            n = sum(len(cf(o, a, o2, info)[2]) for o, a, o2, info in trans)
        secs = time.perf_counter() - t0
        per_step[key] = n / len(trans)
        return secs / n
    return run


def _runs(lw: ModuleType, anbcn: Machine, steps: int, cf_steps: int,
          per_step: dict[str, float]) -> dict[str, Callable[[int], float]]:
    import cra_lang

    runs: dict[str, Callable[[int], float]] = {
        "pycrm_letterworld": lambda r: step_loop(lw.make_cross_product(), steps, r),
        "ours_letterworld": lambda r: step_loop(ours_env(anbcn), steps, r),
    }
    for name in OFFICE_SPECS:
        m = cra_lang.load_machine(spec_path(f"specs/officeworld/{name}.cra"))
        runs[f"ours_officeworld_{name}"] = (
            lambda r, m=m: step_loop(ours_env(m, "OfficeWorld-v0"), steps, r))
    variants = {
        "same_12_configs": lambda: ours_env(anbcn, configurations=pycrm_like_set(anbcn)),
        "seen": lambda: ours_env(anbcn, configurations="seen"),
        "reachable_h100": lambda: ours_env(anbcn, configurations="reachable"),
    }
    runs["pycrm_cf"] = _cf_run(lw.make_cross_product, cf_steps, per_step, "pycrm", True)
    for key, make in variants.items():
        runs[f"ours_cf_{key}"] = _cf_run(make, cf_steps, per_step, key, False)
    return runs


def run_benchmark(repeats: int = 5, steps: int = 20_000, cf_steps: int = 2_000,
                  verify_steps: int = 5_000, seed: int = 0, say: Say = quiet,
                  on_round: Progress | None = None) -> dict[str, object]:
    """Verify the machine layers agree, then time both sides; a JSON-ready dict of figures."""
    if repeats < 1 or steps < 1 or cf_steps < 1 or verify_steps < 1:
        raise BenchError("--repeats, --steps, --cf-steps and --verify-steps must be >= 1")
    say("env: verifying both sides agree")
    lw, pair = load_letterworld()
    checked = verify_letterworld(lw, pair, verify_steps, seed)
    per_step: dict[str, float] = {}
    say("env: timing")
    t = interleaved_runs(_runs(lw, pair.ours, steps, cf_steps, per_step), repeats, on_round)
    return {"benchmark": "env", "repeats": repeats, "steps": steps, "cf_transitions": cf_steps,
            "verified": checked, **_figures(t, per_step),
            "samples_s_per_unit": {k: list(v.samples) for k, v in t.items()},
            "environment": environment()}


def _figures(t: dict[str, Timing], per_step: dict[str, float]) -> dict[str, object]:
    letter = {"pycrm": t["pycrm_letterworld"].rate, "cra_lang": t["ours_letterworld"].rate}
    letter["ratio"] = letter["cra_lang"] / letter["pycrm"]
    office = {name: t[f"ours_officeworld_{name}"].rate for name in OFFICE_SPECS}
    cf: dict[str, object] = {"pycrm": t["pycrm_cf"].rate}
    for key in ("same_12_configs", "seen", "reachable_h100"):
        cf[key] = t[f"ours_cf_{key}"].rate
        cf[f"ratio_{key}"] = t["pycrm_cf"].median / t[f"ours_cf_{key}"].median
    cf["experiences_per_ground_step"] = dict(per_step)
    return {"letterworld_steps_per_s": letter, "officeworld_steps_per_s": office,
            "letterworld_counterfactual_experiences_per_s": cf}


def format_report(res: dict[str, Any]) -> str:
    """A short human-readable summary of `run_benchmark`'s dict."""
    lt, off = res["letterworld_steps_per_s"], res["officeworld_steps_per_s"]
    cf = res["letterworld_counterfactual_experiences_per_s"]
    per = cf["experiences_per_ground_step"]
    v = res["verified"]
    lines = [f"env benchmark vs pyrewardmachines {res['environment']['pyrewardmachines']} "
             f"(median of {res['repeats']} interleaved rounds)",
             f"verified: {v['letterworld_steps']} LetterWorld steps, "
             f"{v['counterfactual_experiences']} counterfactual experiences agree",
             f"LetterWorld wrapped steps/s   pycrm {lt['pycrm']:>12,.0f}   ours "
             f"{lt['cra_lang']:>12,.0f}   x{lt['ratio']:.1f}",
             "OfficeWorld wrapped steps/s (ours) "
             + " / ".join(f"{name.split('_')[1]} {rate:,.0f}" for name, rate in off.items())]
    for key in ("same_12_configs", "seen", "reachable_h100"):
        lines.append(f"counterfactual exp/s {key:<16} pycrm {cf['pycrm']:>12,.0f}   ours "
                     f"{cf[key]:>12,.0f}   x{cf[f'ratio_{key}']:.1f}  "
                     f"({per[key]:.1f} vs {per['pycrm']:.1f} per step)")
    return "\n".join(lines)
