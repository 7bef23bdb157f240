"""The product MDP wrapper: env_checker, planned policies completing every task, counterfactual
arrays against the scalar machine, compatibility errors and seeded reproducibility."""

from __future__ import annotations

import warnings
from collections import deque
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import cra_lang
from cra_lang.envs import LetterWorld, OfficeWorld, OfficeWorldMail, PuckWorld
from cra_lang.envs.base import DOWN, GRID_MOVES, LEFT, RIGHT, UP
from cra_lang.envs.officeworld import OBJECTS
from cra_lang.envs.officeworld import move as office_move
from cra_lang.rl.product import CRAEnv, ProductError

ROOT = Path(__file__).resolve().parents[2]
PAIRS = [
    ("LetterWorld-v0", "letterworld/anbcn.cra"),
    ("OfficeWorld-v0", "officeworld/rm_t1_coffee.cra"),
    ("OfficeWorld-v0", "officeworld/rm_t2_mail.cra"),
    ("OfficeWorld-v0", "officeworld/rm_t3_coffee_mail.cra"),
    ("OfficeWorld-v0", "officeworld/rm_t4_patrol.cra"),
    ("OfficeWorldMail-v0", "officeworld/mail_coffee.cra"),
    ("PuckWorld-v0", "puckworld/t1t2t3_sparse.cra"),
    ("PuckWorld-v0", "puckworld/t1t2t3_dense.cra"),
]


def spec_path(rel: str) -> Path:
    path = ROOT / "specs" / rel
    if not path.exists():
        pytest.skip(f"spec specs/{rel} is missing")
    return path


def wrap(env_id: str, rel: str, **kwargs) -> CRAEnv:
    return CRAEnv(gym.make(env_id).unwrapped, spec_path(rel), **kwargs)


# ---------------------------------------------------------------------------- env_checker
@pytest.mark.parametrize("dict_obs", [False, True])
@pytest.mark.parametrize("env_id, rel", PAIRS)
def test_check_env(env_id, rel, dict_obs):
    env = wrap(env_id, rel, dict_obs=dict_obs, counter_scale=10.0)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    ours = [str(w.message) for w in caught if "different from the unwrapped" not in
            str(w.message)]
    assert not ours, ours
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)


def test_observation_layout_follows_appendix_c():
    env = wrap("LetterWorld-v0", "letterworld/anbcn.cra", counter_scale=4.0)
    ground = env.unwrapped
    obs, info = env.reset(seed=3, options={"n": 2})
    g = ground.observation_space.n
    m = env.machine
    assert obs.shape == (g + m.num_states + m.num_counters,) and obs.dtype == np.float32
    assert obs[:g].argmax() == ground._obs() and obs[:g].sum() == 1
    assert obs[g + m.start] == 1 and obs[g:g + m.num_states].sum() == 1
    assert info["machine_state"] == m.start and info["label"] == 0
    obs, *_ = env.step(LEFT)
    obs, _, _, _, info = env.step(LEFT)  # arrive at A: n = 1
    assert info["labels"] == frozenset({"A"}) and info["counters"] == (1,)
    assert obs[-1] == pytest.approx(1 / 4.0)
    assert env.ground_part(obs) == ground._obs()


# ---------------------------------------------------------------------------- planning
def bfs(start, goal, step, avoid=frozenset(), actions=(UP, RIGHT, DOWN, LEFT)):
    """Shortest action sequence from start to goal with `step`, never entering `avoid`."""
    prev = {start: None}
    queue = deque([start])
    while queue:
        cell = queue.popleft()
        if cell == goal:
            break
        for a in actions:
            nxt = step(cell, a)
            if nxt not in prev and (nxt not in avoid or nxt == goal):
                prev[nxt] = (cell, a)
                queue.append(nxt)
    if goal not in prev:
        raise AssertionError(f"no path from {start} to {goal}")
    path = []
    while prev[goal] is not None:
        goal, a = prev[goal]
        path.append(a)
    return path[::-1]


def run_actions(env, actions):
    """Step through `actions`; stop at termination; return (total reward, last info, done)."""
    total, info, term = 0.0, {}, False
    for a in actions:
        _, r, term, trunc, info = env.step(a)
        total += r
        if term or trunc:
            break
    return total, info, term


class Planner:
    """Drives a wrapped grid env by BFS, counting arrivals by stepping out and back in."""

    def __init__(self, env: CRAEnv, step, position):
        self.env, self.step_fn, self.position = env, step, position
        self.total, self.info, self.done = 0.0, {}, False

    def act(self, actions):
        for a in actions:
            assert not self.done, "the episode ended before the plan did"
            _, r, term, trunc, self.info = self.env.step(a)
            self.total += r
            self.done = term or trunc

    def go(self, goal, avoid=frozenset()):
        self.act(bfs(self.position(), goal, self.step_fn, avoid))

    def arrive(self, goal, times, avoid=frozenset()):
        """Arrive at `goal` `times` times (out to a free neighbour and back in between)."""
        for i in range(times):
            if i:
                here = self.position()
                a = next(a for a in (UP, RIGHT, DOWN, LEFT)
                         if self.step_fn(here, a) not in avoid | {here})
                back = next(b for b in (UP, RIGHT, DOWN, LEFT)
                            if self.step_fn(self.step_fn(here, a), b) == here)
                self.act([a, back])
            else:
                self.go(goal, avoid)


def letter_step(env: LetterWorld):
    def step(cell, a):
        dx, dy = GRID_MOVES[a]
        return (min(max(cell[0] + dx, 0), env.width - 1),
                min(max(cell[1] + dy, 0), env.height - 1))
    return step


@pytest.mark.parametrize("n", [1, 2, 3, 5])
def test_anbcn_planned_policy_completes(n):
    env = wrap("LetterWorld-v0", "letterworld/anbcn.cra")
    env.reset(seed=n, options={"n": n})
    lw = env.unwrapped
    p = Planner(env, letter_step(lw), lambda: lw.position)
    p.arrive(lw.a_cell, n)
    assert env.counters == (n,)
    p.arrive(lw.b_cell, 2)  # step out and back in to see the B that replaced A
    assert env.machine.states[env.state] == "u1"
    p.arrive(lw.c_cell, n)
    assert env.counters == (0,) and not p.done
    p.act([UP])  # the n == 0 edge fires on the next step
    assert p.done and env.machine.accepting[env.state] and p.total == 1.0


def test_anbcn_wrong_order_fails():
    env = wrap("LetterWorld-v0", "letterworld/anbcn.cra")
    env.reset(seed=0, options={"n": 2})
    lw = env.unwrapped
    p = Planner(env, letter_step(lw), lambda: lw.position)
    p.go(lw.c_cell)
    assert p.done and env.machine.rejecting[env.state] and p.total == 0.0


def office_position(env):
    return lambda: env.unwrapped.position


def cells(*props):
    return frozenset(c for c, p in OBJECTS.items() if p in props)


def nearest(start, props, avoid):
    return min(cells(*props), key=lambda c: len(bfs(start, c, office_move, avoid)))


OFFICE_PLANS = {
    "rm_t1_coffee.cra": ["f", "g"],
    "rm_t2_mail.cra": ["e", "g"],
    "rm_t3_coffee_mail.cra": ["e", "f", "g"],
    "rm_t4_patrol.cra": ["a", "b", "c", "d"],
}


@pytest.mark.parametrize("name", sorted(OFFICE_PLANS))
def test_officeworld_rm_planned_policy_completes(name):
    env = wrap("OfficeWorld-v0", f"officeworld/{name}")
    env.reset(seed=0)
    p = Planner(env, office_move, office_position(env))
    avoid = cells("n")
    for prop in OFFICE_PLANS[name]:
        p.go(nearest(env.unwrapped.position, prop, avoid), avoid)
    assert p.done and env.machine.accepting[env.state] and p.total == 1.0
    assert not p.info["ground_terminated"]


@pytest.mark.parametrize("name", sorted(OFFICE_PLANS))
def test_officeworld_rm_decoration_fails(name):
    env = wrap("OfficeWorld-v0", f"officeworld/{name}")
    env.reset(seed=0)
    p = Planner(env, office_move, office_position(env))
    p.go((4, 1))  # the decoration next to the start
    assert p.done and env.machine.rejecting[env.state] and p.total == 0.0


@pytest.mark.parametrize("mail", [1, 2, 3])
def test_mail_coffee_planned_policy_completes(mail):
    env = wrap("OfficeWorldMail-v0", "officeworld/mail_coffee.cra")
    env.reset(seed=mail, options={"mail": mail})
    p = Planner(env, office_move, office_position(env))
    e, g = next(iter(cells("e"))), next(iter(cells("g")))
    p.arrive(e, mail + 1, avoid=cells("n", "f", "g"))  # the last visit finds the box empty
    assert p.info["labels"] == frozenset({"x"})
    f = nearest(env.unwrapped.position, "f", cells("n", "g"))
    p.arrive(f, mail, avoid=cells("n", "g", "f") - {f})
    p.arrive(g, mail, avoid=cells("n", "f"))
    assert p.done and env.machine.accepting[env.state] and p.total == 1.0


def chase(env: PuckWorld, i: int) -> int:
    """Bang-bang tracker of target i (predicts both bodies a few steps ahead)."""
    goal = env.targets[i] + 3.0 * env.target_vel[i]
    err = goal - (env.agent + 5.0 * env.agent_vel)
    axis = int(np.argmax(np.abs(err)))
    if abs(err[axis]) < 0.01:
        return 4
    if axis == 0:
        return RIGHT if err[0] > 0 else LEFT
    return UP if err[1] > 0 else DOWN


@pytest.mark.parametrize("rel, final", [("puckworld/t1t2t3_sparse.cra", 1.0),
                                        ("puckworld/t1t2t3_dense.cra", 100.0)])
def test_puckworld_scripted_tracker_completes(rel, final):
    env = wrap("PuckWorld-v0", rel)
    pw = env.unwrapped
    accepted = 0
    for seed in range(20):
        env.reset(seed=seed)
        rewards, term, trunc = [], False, False
        while not (term or trunc):
            phase = min(env.state, 2)  # u0, u1, u2 are states 0, 1, 2: the target due
            _, r, term, trunc, info = env.step(chase(pw, phase))
            rewards.append(r)
            if env.machine.kinds[env.state] == "normal" and not term:
                assert "E" not in info["labels"]
        if env.machine.accepting[env.state]:
            accepted += 1
            assert rewards[-1] == final
            if final == 1.0:
                assert sum(rewards) == 1.0
            else:
                assert all(r <= 0 for r in rewards[:-1])
        if accepted >= 2:
            break
    assert accepted >= 2


# ---------------------------------------------------------------------------- counterfactuals
@pytest.mark.parametrize("env_id, rel, configs", [
    ("LetterWorld-v0", "letterworld/anbcn.cra", "seen"),
    ("LetterWorld-v0", "letterworld/anbcn.cra", "reachable"),
    ("OfficeWorldMail-v0", "officeworld/mail_coffee.cra", "seen"),
    ("PuckWorld-v0", "puckworld/t1t2t3_dense.cra", "seen"),
])
def test_counterfactual_experience_matches_scalar_machine(env_id, rel, configs):
    env = wrap(env_id, rel, configurations=configs, counter_scale=2.0, horizon=30)
    m = env.machine
    obs, _ = env.reset(seed=1)
    rng = np.random.default_rng(0)
    for _ in range(30):
        a = int(rng.integers(env.action_space.n))
        nobs, r, term, trunc, info = env.step(a)
        o, acts, rew, no, done = env.counterfactual_experience(obs, a, nobs, info)
        n = len(rew)
        assert o.shape == no.shape == (n, env.obs_dim) and (acts == a).all()
        feats = info.get("features")
        for i in range(n):
            u = int(o[i, env._u_off:env._c_off].argmax())
            c = tuple(round(float(x) * 2.0) for x in o[i, env._c_off:])
            assert not m.terminal[u]
            nu, nc, nr = m.step(u, c, info["label"], feats)
            assert int(no[i, env._u_off:env._c_off].argmax()) == nu
            assert tuple(round(float(x) * 2.0) for x in no[i, env._c_off:]) == nc
            assert rew[i] == pytest.approx(nr) and done[i] == m.terminal[nu]
            assert np.array_equal(o[i, :env._u_off], obs[:env._u_off])
            assert np.array_equal(no[i, :env._u_off], nobs[:env._u_off])
        # the real transition is one of the counterfactual ones
        if not term:
            real = np.flatnonzero((no == nobs).all(axis=1))
            assert real.size >= 1 and rew[real[0]] == pytest.approx(r)
        obs = nobs
        if term or trunc:
            obs, _ = env.reset()


def test_counterfactual_experience_with_dict_observations():
    env = wrap("LetterWorld-v0", "letterworld/anbcn.cra", dict_obs=True)
    obs, _ = env.reset(seed=0, options={"n": 1})
    nobs, _, _, _, info = env.step(LEFT)
    nobs, _, _, _, info = env.step(LEFT)  # A
    o, _, rew, no, done = env.counterfactual_experience(obs, LEFT, nobs, info)
    assert len(rew) == len(done) == len(o["state"])
    assert set(o) == {"ground", "state", "counters"}
    assert (no["ground"] == nobs["ground"]).all() and (o["ground"] == obs["ground"]).all()
    assert (no["counters"][:, 0] == o["counters"][:, 0] + (o["state"] == 0)).all()
    assert env.observation_space["counters"].contains(no["counters"][0])


def test_encode_batches_ground_observations():
    env = wrap("OfficeWorld-v0", "officeworld/rm_t4_patrol.cra")
    states = np.array([0, 1, 2])
    out = env.encode(np.array([5, 6, 7]), states, np.zeros((3, 0)))
    assert out.shape == (3, env.obs_dim)
    assert out[:, :108].argmax(axis=1).tolist() == [5, 6, 7]
    assert out[:, 108:].argmax(axis=1).tolist() == [0, 1, 2]


# ---------------------------------------------------------------------------- compatibility
def test_missing_proposition_is_named():
    text = "machine m\npropositions A, Z exclusive\nstates u\nstart u\naccept d\n" \
           "u -> d on Z reward 1\nu -> u otherwise\n"
    with pytest.raises(ProductError, match="Z"):
        CRAEnv(LetterWorld(), cra_lang.load_machine(text))


def test_missing_feature_is_named():
    text = ("machine m\npropositions A, B, C exclusive\nfeatures speed in [0, 1]\nstates u\n"
            "start u\naccept d\nu -> d on A reward speed\nu -> u otherwise\n")
    with pytest.raises(ProductError, match="speed"):
        CRAEnv(LetterWorld(), cra_lang.load_machine(text))


def test_exclusive_mismatch():
    text = "machine m\npropositions T1, E exclusive\nstates u\nstart u\naccept d\n" \
           "u -> d on T1 reward 1\nu -> u otherwise\n"
    with pytest.raises(ProductError, match="exclusive"):
        CRAEnv(PuckWorld(), cra_lang.load_machine(text))
    loose = "machine m\npropositions a, b\nstates u\nstart u\naccept d\n" \
            "u -> d on a reward 1\nu -> u otherwise\n"
    with pytest.warns(UserWarning, match="exclusive"):
        CRAEnv(OfficeWorld(), cra_lang.load_machine(loose))


def test_env_without_propositions_is_rejected():
    with pytest.raises(ProductError, match="propositions"):
        CRAEnv(gym.make("CartPole-v1").unwrapped, spec_path("letterworld/anbcn.cra"))


# ---------------------------------------------------------------------------- reproducibility
@pytest.mark.parametrize("env_id, rel", [PAIRS[0], PAIRS[5], PAIRS[7]])
def test_seeds_reproduce_episodes(env_id, rel):
    def episode(seed):
        env = wrap(env_id, rel)
        obs, _ = env.reset(seed=seed)
        env.action_space.seed(seed)
        trace = [np.concatenate([obs, [0.0, 0, 0, 0]])]
        for _ in range(200):
            obs, r, term, trunc, info = env.step(env.action_space.sample())
            trace.append(np.concatenate([obs, [r, term, trunc, info["label"]]]))
            if term or trunc:
                break
        return np.stack(trace)

    a, b, c = episode(7), episode(7), episode(8)
    assert np.array_equal(a, b)
    assert a.shape != c.shape or not np.array_equal(a, c)


def test_ground_environment_mismatch_vs_office():
    env = OfficeWorldMail()
    with pytest.raises(ProductError, match="x"):
        # rm specs run on the mail variant, but mail_coffee needs `x`, absent from OfficeWorld
        CRAEnv(OfficeWorld(), spec_path("officeworld/mail_coffee.cra"))
    CRAEnv(env, spec_path("officeworld/rm_t1_coffee.cra"))
