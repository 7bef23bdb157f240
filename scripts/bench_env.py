"""Benchmark: product-MDP steps/s and counterfactual experiences/s, cra-lang vs pycrm 1.1.1.

Not a test.  Both sides run in this one process, alternating, and report the median of several
repeats, so the ratios compare like with like on whatever machine runs it:

    .venv/bin/python scripts/bench_env.py [--repeats 5] [--steps 20000] [--quick]

pycrm 1.1.1 ships no environment, so its LetterWorld example is re-created below from the
pycrm repository (github.com/TristanBester/pycrm): the ground env from
`examples/letter/ground.py`, the labelling function, counting reward machine and cross product
from `examples/introduction/core/{label,machine,crossproduct}.py`.  Only what the benchmark
needs is kept (no rendering).  pycrm's `CrossProduct.generate_counterfactual_experience` ranges
over its machine states × `sample_counter_configurations()` (u in {0, 1}, c in 0..5: 12).

cra-lang runs `specs/letterworld/anbcn.cra` on `LetterWorld-v0` and the four OfficeWorld RM specs
on `OfficeWorld-v0` through `CRAEnv`; counterfactual experience is measured over three
configuration sets: the same 12 configurations as pycrm, the configurations seen so far
(the thesis footnote) and every configuration reachable within the spec's horizon.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from enum import Enum, auto
from pathlib import Path

import gymnasium as gym
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

# ----------------------------------------------------------------------------- pycrm side
from pycrm.automaton import CountingRewardMachine  # noqa: E402
from pycrm.crossproduct import CrossProduct  # noqa: E402
from pycrm.label import LabellingFunction  # noqa: E402

import cra_lang  # noqa: E402
import cra_lang.envs  # noqa: E402
from cra_lang.machine.counterfactual import SeenConfigurations  # noqa: E402
from cra_lang.rl.product import CRAEnv  # noqa: E402


class PycrmLetterWorld(gym.Env):
    """pycrm examples/letter/ground.py: A turns into B with probability 0.1 per visit."""

    RIGHT, LEFT, UP, DOWN = 0, 1, 2, 3
    A_POSITION = np.array([1, 1])
    C_POSITION = np.array([1, 5])
    N_ROWS, N_COLS = 3, 7

    def __init__(self) -> None:
        self.action_space = gym.spaces.Discrete(4)
        self.observation_space = gym.spaces.Box(low=0, high=100, shape=(3,), dtype=np.int32)

    def reset(self, *, seed=None, options=None):
        self.symbol_seen = False
        self.agent_position = np.array([1, 3])
        return self._get_obs(), {}

    def _get_obs(self):
        symbol_seen = np.array([1]) if self.symbol_seen else np.array([0])
        return np.concatenate([symbol_seen, self.agent_position])

    def step(self, action):
        self._update_agent_position(action)
        if not self.symbol_seen and np.array_equal(self.agent_position, self.A_POSITION):
            self.symbol_seen = np.random.random() < 0.1
        return self._get_obs(), 0, False, False, {}

    def _update_agent_position(self, action):
        row, col = self.agent_position
        if action == self.RIGHT:
            n_row, n_col = row, col + 1 if col < self.N_COLS - 1 else col
        elif action == self.LEFT:
            n_row, n_col = row, col - 1 if col > 0 else col
        elif action == self.UP:
            n_col, n_row = col, row - 1 if row > 0 else row
        elif action == self.DOWN:
            n_col, n_row = col, row + 1 if row < self.N_ROWS - 1 else row
        else:
            raise ValueError(f"Invalid action {action}.")
        self.agent_position = (n_row, n_col)


class Symbol(Enum):
    A = auto()
    B = auto()
    C = auto()


class PycrmLetterLabels(LabellingFunction[np.ndarray, int]):
    """pycrm examples/introduction/core/label.py."""

    A_B_POSITION = np.array([1, 1])
    C_POSITION = np.array([1, 5])

    @LabellingFunction.event
    def test_symbol_a(self, obs, action, next_obs):
        if next_obs[0] == 0 and np.array_equal(next_obs[1:], self.A_B_POSITION):
            return Symbol.A
        return None

    @LabellingFunction.event
    def test_symbol_b(self, obs, action, next_obs):
        if next_obs[0] == 1 and np.array_equal(next_obs[1:], self.A_B_POSITION):
            return Symbol.B
        return None

    @LabellingFunction.event
    def test_symbol_c(self, obs, action, next_obs):
        if next_obs[0] == 1 and np.array_equal(next_obs[1:], self.C_POSITION):
            return Symbol.C
        return None


class PycrmLetterCRM(CountingRewardMachine):
    """pycrm examples/introduction/core/machine.py (A^N B C^N, reward -0.1 per step, 1 at end)."""

    def __init__(self) -> None:
        super().__init__(env_prop_enum=Symbol)

    @property
    def u_0(self):
        return 0

    @property
    def c_0(self):
        return (0,)

    def _get_state_transition_function(self):
        return {0: {"A / (-)": 0, "B / (-)": 1, "C / (-)": 0, "/ (-)": 0},
                1: {"A / (-)": 1, "B / (-)": 1, "C / (NZ)": 1, "C / (Z)": -1, "/ (-)": 1}}

    def _get_counter_transition_function(self):
        return {0: {"A / (-)": (1,), "B / (-)": (0,), "C / (-)": (0,), "/ (-)": (0,)},
                1: {"A / (-)": (0,), "B / (-)": (0,), "C / (NZ)": (-1,), "C / (Z)": (0,),
                    "/ (-)": (0,)}}

    def _get_reward_transition_function(self):
        return {0: {"A / (-)": -0.1, "B / (-)": -0.1, "C / (-)": -0.1, "/ (-)": -0.1},
                1: {"A / (-)": -0.1, "B / (-)": -0.1, "C / (NZ)": -0.1, "C / (Z)": 1,
                    "/ (-)": -0.1}}

    def sample_counter_configurations(self):
        return [(i,) for i in range(6)]


class PycrmLetterCrossProduct(CrossProduct):
    """pycrm examples/introduction/core/crossproduct.py."""

    def __init__(self, ground_env, crm, lf, max_steps):
        super().__init__(ground_env, crm, lf, max_steps)
        self.observation_space = gym.spaces.Box(low=0, high=100, shape=(5,), dtype=np.int32)
        self.action_space = self.ground_env.action_space

    def _get_obs(self, ground_obs, u, c):
        return np.array([ground_obs[0], ground_obs[1], ground_obs[2], u, c[0]])


# ----------------------------------------------------------------------------- timing
def median_rate(fn, repeats: int) -> tuple[float, list[float]]:
    """Median of `repeats` runs of fn() -> (count, seconds), as count per second."""
    rates = []
    for _ in range(repeats):
        count, secs = fn()
        rates.append(count / secs)
    return statistics.median(rates), rates


def step_loop(env, steps: int, seed: int):
    """Random actions through a wrapped env, resetting on episode end: (steps, seconds)."""
    actions = np.random.default_rng(seed).integers(env.action_space.n, size=steps).tolist()
    env.reset(seed=seed)
    t0 = time.perf_counter()
    for a in actions:
        _, _, term, trunc, _ = env.step(a)
        if term or trunc:
            env.reset()
    return steps, time.perf_counter() - t0


def record_pycrm(cp, steps: int, seed: int):
    """Ground transitions of a random walk in pycrm's cross product."""
    np.random.seed(seed)
    rng = np.random.default_rng(seed)
    out = []
    cp.reset(seed=seed)
    for a in rng.integers(4, size=steps).tolist():
        _, _, term, trunc, _ = cp.step(a)
        out.append((cp._ground_obs, a, cp._ground_obs_next))
        if term or trunc:
            cp.reset()
    return out


def pycrm_cf(cp, transitions):
    t0 = time.perf_counter()
    n = 0
    for g, a, g2 in transitions:
        n += len(cp.generate_counterfactual_experience(g, a, g2)[3])
    return n, time.perf_counter() - t0


def record_ours(env: CRAEnv, steps: int, seed: int):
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


def ours_cf(env: CRAEnv, transitions):
    t0 = time.perf_counter()
    n = 0
    for o, a, o2, info in transitions:
        n += len(env.counterfactual_experience(o, a, o2, info)[2])
    return n, time.perf_counter() - t0


def pycrm_like_set(machine) -> SeenConfigurations:
    """The 12 configurations pycrm ranges over (u0/u1 × n = 0..5), fixed."""
    configs = SeenConfigurations(machine, add_successors=False)
    u = np.repeat([machine.state_index("u0"), machine.state_index("u1")], 6)
    configs.observe(u, np.tile(np.arange(6), 2).reshape(-1, 1))
    return configs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--cf-steps", type=int, default=2000,
                    help="ground transitions replayed for counterfactual generation")
    ap.add_argument("--quick", action="store_true", help="1 repeat, few steps (smoke run)")
    args = ap.parse_args(argv)
    if args.quick:
        args.repeats, args.steps, args.cf_steps = 1, 2000, 200
    if args.repeats < 1 or args.steps < 1 or args.cf_steps < 1:
        print("error: --repeats, --steps and --cf-steps must be positive", file=sys.stderr)
        return 2

    anbcn = cra_lang.load_machine(ROOT / "specs/letterworld/anbcn.cra")
    res: dict[str, object] = {"repeats": args.repeats, "steps": args.steps,
                              "cf_transitions": args.cf_steps}

    def pycrm_env():
        return PycrmLetterCrossProduct(PycrmLetterWorld(), PycrmLetterCRM(),
                                       PycrmLetterLabels(), max_steps=100)

    def ours_env(machine=anbcn, env_id="LetterWorld-v0", **kw):
        return CRAEnv(gym.make(env_id).unwrapped, machine, **kw)

    # wrapped steps/s, alternating sides within each repeat
    p_rates, o_rates = [], []
    for r in range(args.repeats):
        n, s = step_loop(pycrm_env(), args.steps, r)
        p_rates.append(n / s)
        n, s = step_loop(ours_env(), args.steps, r)
        o_rates.append(n / s)
    letter = {"pycrm": statistics.median(p_rates), "cra_lang": statistics.median(o_rates)}
    letter["ratio"] = letter["cra_lang"] / letter["pycrm"]
    res["letterworld_steps_per_s"] = letter

    office = {}
    for name in ("rm_t1_coffee", "rm_t2_mail", "rm_t3_coffee_mail", "rm_t4_patrol"):
        path = ROOT / f"specs/officeworld/{name}.cra"
        if not path.exists():
            office[name] = None
            continue
        m = cra_lang.load_machine(path)
        office[name], _ = median_rate(lambda m=m: step_loop(ours_env(m, "OfficeWorld-v0"),
                                                            args.steps, 0), args.repeats)
    res["officeworld_steps_per_s"] = office

    # counterfactual experiences/s over recorded transitions
    cp = pycrm_env()
    p_trans = record_pycrm(cp, args.cf_steps, 0)
    variants = {
        "same_12_configs": lambda: ours_env(configurations=pycrm_like_set(anbcn)),
        "seen": lambda: ours_env(configurations="seen"),
        "reachable_h100": lambda: ours_env(configurations="reachable"),
    }
    cf: dict[str, object] = {}
    p_cf = []
    o_cf: dict[str, list[float]] = {k: [] for k in variants}
    per_step: dict[str, float] = {}
    for _ in range(args.repeats):
        n, s = pycrm_cf(cp, p_trans)
        p_cf.append(n / s)
        per_step["pycrm"] = n / len(p_trans)
        for key, make in variants.items():
            env = make()
            trans = record_ours(env, args.cf_steps, 0)
            n, s = ours_cf(env, trans)
            o_cf[key].append(n / s)
            per_step[key] = n / len(trans)
    cf["pycrm"] = statistics.median(p_cf)
    for key in variants:
        cf[key] = statistics.median(o_cf[key])
        cf[f"ratio_{key}"] = cf[key] / cf["pycrm"]
    cf["experiences_per_ground_step"] = per_step
    res["letterworld_counterfactual_experiences_per_s"] = cf
    print(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
