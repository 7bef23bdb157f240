"""The lockstep engine: batching independence, the single learner's update, learning budgets."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import cra_lang.envs  # noqa: F401  (registers the ids)
from cra_lang.api import compile as compile_spec
from cra_lang.api import load
from cra_lang.envs.vector import make_vector_env
from cra_lang.experiments.run import ExperimentConfig
from cra_lang.rl.presets import get_preset
from cra_lang.rl.registry import get_algorithm
from cra_lang.rl.tabular import lockstep_tables
from cra_lang.rl.tabular.common import EpsilonSchedule
from cra_lang.rl.tabular.lockstep import (
    LockstepQ,
    build_setup,
    memory_bytes,
    memory_model,
    seeds_that_fit,
    train_lockstep,
)
from cra_lang.rl.tabular.lockstep_hier import LockstepHierarchical
from cra_lang.rl.tabular.lockstep_tables import (
    SMALL_ROWS,
    ActDraws,
    LockstepMemoryError,
    StepUniforms,
    Transitions,
    label_table,
    pick,
    rowmax,
    stream_keys,
    uniforms,
)

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "specs" / "letterworld" / "anbcn.cra"
TIMING = ("wall", "wall_time", "steps_per_second")


def config(algo: str, steps: int, eval_every: int = 1000, eval_episodes: int = 10,
           **hyper) -> ExperimentConfig:
    preset = get_preset("thesis-letterworld")
    h = replace(preset.hyper(algo), **hyper).to_dict()
    return ExperimentConfig(str(SPEC), SPEC.read_text(), "LetterWorld-v0", (algo,), preset.name,
                            {algo: h}, steps, 1, eval_every=eval_every,
                            eval_episodes=eval_episodes)


def _strip(curve: dict) -> dict:
    out = {k: v for k, v in curve.items() if k not in TIMING}
    return out


# ---------------------------------------------------------------- random streams and tables
def test_uniforms_depend_only_on_seed_and_counter():
    a = uniforms(stream_keys([0, 5, 9], 1), np.arange(100, 110))
    b = uniforms(stream_keys([5], 1), np.arange(105, 110))
    assert np.array_equal(a[1, 5:], b[0])
    assert not np.array_equal(a[0], a[1])
    assert not np.array_equal(uniforms(stream_keys([5], 2), np.arange(5)),
                              uniforms(stream_keys([5], 1), np.arange(5)))
    big = uniforms(stream_keys(np.arange(200), 1), np.arange(500)).ravel()
    assert big.min() >= 0.0 and big.max() < 1.0
    assert abs(big.mean() - 0.5) < 0.01 and abs(big.var() - 1 / 12) < 0.005


def test_pick_is_argmax_with_uniform_ties():
    vals = np.array([[0.0, 2.0, 1.0, 2.0], [3.0, 1.0, 1.0, 1.0]])
    assert pick(vals, np.array([0.0, 0.9])).tolist() == [1, 0]
    assert pick(vals, np.array([0.99, 0.5])).tolist() == [3, 0]
    u = uniforms(stream_keys([1], 1), np.arange(40_000))[0]
    counts = np.bincount(pick(np.zeros((u.size, 4)), u), minlength=4)
    assert counts.min() > 9_500 and counts.max() < 10_500


@pytest.mark.parametrize("n_cols", [2, 3, 4, 5])
def test_pick_and_rowmax_agree_with_a_reference_at_every_batch_size(n_cols):
    """Few rows (one `.max` call) and many (the column loop) give the same choices and maxima
    as the definition: the floor(u * n)-th of the n tied columns, in column order."""
    rng = np.random.default_rng(n_cols)
    vals = rng.integers(0, 3, size=(300, n_cols)).astype(np.float64)  # many ties
    u = rng.random(300)
    best = vals.max(axis=1)
    ref = [int(np.flatnonzero(v == m)[int(x * np.count_nonzero(v == m))])
           for v, m, x in zip(vals, best, u, strict=True)]
    assert pick(vals, u).tolist() == ref
    for n in (1, SMALL_ROWS - 1, SMALL_ROWS, 40):  # each row alone and in blocks of n
        got = [pick(vals[i:i + n], u[i:i + n]) for i in range(0, 300, n)]
        assert np.concatenate(got).tolist() == ref
        assert np.array_equal(np.concatenate([rowmax(vals[i:i + n]) for i in range(0, 300, n)]),
                              best)


@pytest.mark.parametrize("schedule", [EpsilonSchedule(1.0, 0.01, 1234),
                                      EpsilonSchedule(0.1, 0.1, 0),
                                      EpsilonSchedule(0.3, 0.05, 7),
                                      EpsilonSchedule(0.9, 0.0, 100_000)])
def test_schedule_values_equal_the_schedule_bit_for_bit(schedule):
    steps = np.concatenate([np.arange(3000), [99_999, 100_000, 100_001, 250_000]])
    got = schedule.at(steps)
    assert got.dtype == np.float64
    assert got.tolist() == [schedule(int(t)) for t in steps]


def test_act_draws_are_the_step_uniforms_worked_out(monkeypatch):
    """Explore flags, random actions, tie-break draws and modes of `ActDraws` are those of
    `StepUniforms(keys, 2).at(t)` and the schedule, across block boundaries."""
    monkeypatch.setattr(lockstep_tables, "ACT_BLOCK", 7)
    keys = stream_keys([0, 4, 9], 1)
    schedule = EpsilonSchedule(1.0, 0.0, 60)
    draws, ref = ActDraws(keys, 4, schedule), StepUniforms(keys, 2)
    modes = set()
    for t in [*range(1, 80), 5, 200, 3]:  # forwards, then jumps back and ahead
        j = draws.at(t)
        u = ref.at(t)
        explore = u[:, 0] < schedule(t - 1)
        assert np.array_equal(draws.explore[j], explore)
        assert np.array_equal(draws.u1[j], u[:, 1])
        assert np.array_equal(draws.random[j], (u[:, 1] * 4).astype(np.int64))
        mode = ActDraws.ALL if explore.all() else ActDraws.SOME if explore.any() else \
            ActDraws.NONE
        assert draws.mode[j] == mode
        modes.add(mode)
    assert modes == {ActDraws.ALL, ActDraws.SOME, ActDraws.NONE}


def test_transitions_and_labels_match_the_machine():
    m = compile_spec(load(SPEC.read_text(), file=str(SPEC)))
    from cra_lang.machine.configurations import ConfigurationIndex

    index = ConfigurationIndex(m)
    u0, c0 = m.initial()
    index.add(np.array([u0]), np.array([c0]).reshape(1, -1))
    trans = Transitions(m, index)
    table = label_table(m, ("A", "B", "C"))
    rng = np.random.default_rng(0)
    ids = np.zeros(1, dtype=np.int64)
    u, c = u0, c0
    for _ in range(300):
        mask = int(rng.choice([0, 1, 2, 4], p=[0.1, 0.6, 0.1, 0.2]))
        props = frozenset(p for i, p in enumerate("ABC") if mask >> i & 1)
        nid, r, term = trans.lookup(ids, np.array([table[mask]]))
        u, c, r_ref = m.step(u, c, m.label_index(props))
        assert (index.states[nid[0]], tuple(index.counters[nid[0]])) == (u, c)
        assert r[0] == r_ref and term[0] == m.terminal[u]
        ids = nid
        if m.terminal[u]:
            u, c, ids = u0, c0, np.zeros(1, dtype=np.int64)


# ---------------------------------------------------------------- the single learner's update
@pytest.mark.parametrize("algo", ["ql", "cql", "crm", "ql+rs", "cql+rs"])
def test_same_transitions_give_the_single_learners_q(algo):
    """Fed the same experience, one seed's Q equals the registry agent's, configuration by
    configuration (the learning rule is the same; only the random streams differ)."""
    cfg = config(algo, 2000, lr=0.5, q_init=0.5)  # q_init != 0: every update moves Q
    setup = build_setup(cfg, algo)
    venv = make_vector_env("LetterWorld-v0", {}, 1)
    env = gym.make("LetterWorld-v0").unwrapped
    hyper = get_preset("thesis-letterworld").hyper(algo)
    hyper = replace(hyper, lr=0.5, q_init=0.5)
    agent = get_algorithm(algo).factory(setup.task, env, hyper,
                                        np.random.default_rng(0), cfg.steps)
    engine = LockstepQ(setup, [3], venv, cfg.steps)
    obs = venv.reset(seeds=[3])
    o, _ = env.reset(seed=3)
    agent.begin(o)
    rng = np.random.default_rng(1)
    for _ in range(cfg.steps):
        a = int(rng.choice(4, p=[0.2, 0.2, 0.2, 0.4]))
        nxt, masks, term, _ = venv.step(np.array([a]))
        o2, _, te, tr, info = env.step(a)
        done_ref = agent.learn(o, a, o2, info["labels"], None, te, tr)
        done = engine.learn(obs, np.array([a]), nxt, masks, term)
        assert bool(done[0]) == done_ref and nxt[0] == o2
        if done_ref or te or tr:
            obs = venv.reset(mask=np.array([True]))
            o, _ = env.reset()
            agent.begin(o)
            engine.begin(np.array([True]))
        else:
            obs, o = nxt, o2
    ref_index = agent.configs.index
    ids = np.arange(len(engine.index))
    ref_ids = ref_index.lookup(engine.index.states[ids], engine.index.counters[ids])
    learned = 0
    for cid, rid in zip(ids, ref_ids, strict=True):
        mine = engine.q[0, cid]
        ref = agent.q.data[rid] if rid >= 0 else np.full_like(mine, hyper.q_init)
        np.testing.assert_allclose(mine, ref, rtol=0, atol=1e-12)
        learned += int(np.any(mine != hyper.q_init))
    assert learned >= 5
    assert abs(engine.flux[0] - agent.flux) < 1e-9


def _drive(algo: str, steps: int, seed: int = 3, q_init: float = 0.5, **extra):
    """Feed one seed of the engine and the registry agent the same random experience."""
    cfg = config(algo, steps, lr=0.5, q_init=q_init, **extra)
    setup = build_setup(cfg, algo)
    venv = make_vector_env("LetterWorld-v0", {}, 1)
    env = gym.make("LetterWorld-v0").unwrapped
    hyper = replace(get_preset("thesis-letterworld").hyper(algo), lr=0.5, q_init=q_init,
                    **extra)
    agent = get_algorithm(algo).factory(setup.task, env, hyper, np.random.default_rng(0), steps)
    engine = LockstepHierarchical(setup, [seed], venv, steps)
    obs = venv.reset(seeds=[seed])
    o, _ = env.reset(seed=seed)
    agent.begin(o)
    rng = np.random.default_rng(1)
    for _ in range(steps):
        a = int(rng.choice(4, p=[0.2, 0.2, 0.2, 0.4]))
        _follow_option(engine, agent, o)
        nxt, masks, term, trunc = venv.step(np.array([a]))
        o2, _, te, tr, info = env.step(a)
        done_ref = agent.learn(o, a, o2, info["labels"], None, te, tr)
        done = engine.learn(obs, np.array([a]), nxt, masks, term, trunc)
        assert bool(done[0]) == done_ref and nxt[0] == o2
        if done_ref or te or tr:
            obs = venv.reset(mask=np.array([True]))
            o, _ = env.reset()
            agent.begin(o)
            engine.begin(np.array([0]))
        else:
            obs, o = nxt, o2
    return engine, agent, hyper


def _config_key(index, i):
    return int(index.states[i]), tuple(index.counters[i].tolist())


def _follow_option(engine, agent, obs: int) -> None:
    """Let the registry agent choose the option (its own act) and make the engine run it too."""
    was = agent.option
    agent.act(obs)
    if was >= 0 or agent.option < 0:
        assert (engine.option[0] >= 0) == (agent.option >= 0)
        return
    rix = agent.configs.index
    dst = _config_key(rix, agent.configs.options.dst[agent.option])
    cur = engine.cur[0]
    opts = engine.opt_table[cur, : engine.n_opts[cur]]
    match = [o for o in opts.tolist() if _config_key(engine.index, engine.opt_dst[o]) == dst]
    assert len(match) == 1
    engine.option[0], engine.opt_obs[0] = match[0], obs
    engine.opt_ret[0], engine.opt_t[0] = 0.0, 0


@pytest.mark.parametrize(("algo", "extra"), [
    ("hcra", {}), ("hrm", {}), ("hcra+rs", {}), ("hrm+rs", {}),
    ("hrm", {"reject_options": 0, "high_lr": 0.1}), ("hcra", {"reject_options": 0}),
    ("hrm", {"eager_options": 1})])
def test_same_transitions_give_the_single_learners_option_q(algo, extra):
    """Fed the same experience and option choices, one seed's option Q-tables (within options
    and over options) equal the registry agent's, also with reward_machines' options (none
    into `fail`) and its separate learning rate of the policy over options."""
    engine, agent, hyper = _drive(algo, 1500, **extra)
    if extra.get("reject_options") == 0:
        dst = engine.index.states[engine.opt_dst]
        assert not setup_rejecting(engine)[dst].any()
    if extra.get("eager_options"):  # every RM state's options, entered or not
        live = ~engine.setup.machine.terminal[engine.index.states[: len(engine.index)]]
        assert engine.expanded[0, : len(engine.index)][live].all()
    ix, rix = engine.index, agent.configs.index

    def key(index, ids):
        return [(int(index.states[i]), tuple(index.counters[i].tolist())) for i in ids]

    ref = dict(zip(zip(key(rix, agent.configs.options.src), key(rix, agent.configs.options.dst),
                       strict=True), range(len(agent.configs.options)), strict=True))
    mine = engine.pair_opt[engine.pair_seed == 0]
    assert len(mine) == len(agent.configs.options) > 3
    moved = high = 0
    for o in mine.tolist():
        rid = ref[(key(ix, [engine.opt_src[o]])[0], key(ix, [engine.opt_dst[o]])[0])]
        np.testing.assert_allclose(engine.q_opt[0, o], agent.q_opt.data[rid], rtol=0,
                                   atol=1e-12)
        np.testing.assert_allclose(engine.q_high[0, o], agent.q_high.data[rid], rtol=0,
                                   atol=1e-12)
        moved += int(np.any(engine.q_opt[0, o] != hyper.q_init))
        high += int(np.any(engine.q_high[0, o] != hyper.q_init))
    assert moved >= 3 and high >= 2
    assert abs(engine.flux[0] - agent.flux) < 1e-9


def setup_rejecting(engine: LockstepHierarchical) -> np.ndarray:
    return engine.setup.machine.rejecting


def test_a_seed_never_learns_from_configurations_it_has_not_seen():
    cfg = config("cql", 1500, eval_every=1500, eval_episodes=2, lr=0.5, q_init=0.5)
    setup = build_setup(cfg, "cql")
    venv = make_vector_env("LetterWorld-v0", {}, 2)
    engine = LockstepQ(setup, [0, 1], venv, cfg.steps)
    obs = venv.reset(seeds=[0, 1])
    rng = np.random.default_rng(2)
    for _ in range(cfg.steps):  # seed 0 walks left a lot (sees many A's), seed 1 never does
        a = np.array([rng.choice(4, p=[0.1, 0.1, 0.1, 0.7]), rng.choice([0, 1, 2])])
        nxt, masks, term, trunc = venv.step(a)
        done = engine.learn(obs, a, nxt, masks, term) | trunc
        if done.any():
            nxt = np.where(done, venv.reset(mask=done), nxt)
            engine.begin(done)
        obs = nxt
    seen = engine.seen[:, : len(engine.index)]
    assert seen[0].sum() > seen[1].sum()
    only0 = np.flatnonzero(seen[0] & ~seen[1])
    assert only0.size and np.all(engine.q[1, only0] == setup.hyper.q_init)
    assert np.any(engine.q[0, only0] != setup.hyper.q_init)


# ---------------------------------------------------------------- batching independence
@pytest.mark.slow
@pytest.mark.parametrize("algo", ["cql", "ql", "crm", "hcra", "hrm+rs"])
def test_results_do_not_depend_on_batching(algo):
    cfg = config(algo, 2500, eval_every=500, eval_episodes=3)
    together = train_lockstep(cfg, algo, range(8))
    alone = train_lockstep(cfg, algo, [5])
    assert [c["seed"] for c in together] == list(range(8))
    assert _strip(together[5]) == _strip(alone[0])
    assert _strip(together[4]) != _strip(together[5])
    assert set(together[0]) == {
        "algo", "seed", "complete", "steps", "success", "eval_return", "eval_length",
        "eval_success_length", "train_return", "train_success", "episodes", "wall", "flux",
        "steps_to_solve", "final_success", "auc", "wall_time", "steps_per_second", "agent"}


# ---------------------------------------------------------------- learns as well as today
@pytest.mark.slow
@pytest.mark.parametrize(("algo", "steps"), [("cql", 5000), ("crm", 5000), ("ql", 20000)])
def test_learns_anbcn_within_todays_budget(algo, steps):
    curves = train_lockstep(config(algo, steps), algo, range(5))
    solved = [c["steps_to_solve"] for c in curves if c["steps_to_solve"] is not None]
    assert len(solved) >= 4, [c["steps_to_solve"] for c in curves]
    assert all(c["final_success"] == 1.0 for c in curves if c["steps_to_solve"] is not None)


# ---------------------------------------------------------------- memory and coverage
def test_memory_is_known_before_starting():
    cfg = config("cql", 1000)
    zero, one, hundred = (memory_bytes(cfg, "cql", n) for n in (0, 1, 100))
    assert hundred - zero == 100 * (one - zero) > 0  # linear in the seeds
    assert one - zero >= 203 * 84 * 4 * 8  # Q over the ~203 configurations within 101 steps
    fit = seeds_that_fit(cfg, "cql", hundred)
    assert 100 <= fit <= 102
    assert memory_bytes(cfg, "cql", fit + 1) > hundred
    # the bound holds: the engine's Q for 3 seeds after a short run is within it
    setup = build_setup(cfg, "cql")
    engine = LockstepQ(setup, [0, 1, 2], make_vector_env("LetterWorld-v0", {}, 3), 100)
    assert engine.q.nbytes < memory_bytes(cfg, "cql", 3)
    # a caller that knows the union size from experience gets a tighter figure
    assert memory_bytes(cfg, "cql", 100, configurations=40) < hundred / 4
    assert memory_bytes(config("hcra", 1000), "hcra", 10) > memory_bytes(cfg, "cql", 10)


def test_loose_bounds_are_checked_as_the_tables_grow():
    # CQL's configurations grow as they are met: the bound is not exact, so chunks are not
    # shrunk by it; the tables are checked against the budget instead, with a clear message
    assert not memory_model(config("cql", 100), "cql").exact
    assert memory_model(config("crm", 100), "crm").exact  # the emulating RM is enumerated
    assert memory_model(config("cql", 100), "cql", configurations=40).exact
    with pytest.raises(LockstepMemoryError, match=r"run at most \d+ seeds per worker "
                                                  r"\(fewer --seeds per command"):
        train_lockstep(config("cql", 200), "cql", [0, 1, 2, 3], memory_budget=50_000)
    with pytest.raises(LockstepMemoryError, match=r"and one seed's alone need .* fewer "
                                                  r"--workers .* --set rm_horizon=N"):
        train_lockstep(config("cql", 200), "cql", [0], memory_budget=1_000)
    for algo in ("cql", "hcra"):  # a budget that fits changes nothing
        loose = train_lockstep(config(algo, 200, eval_every=100), algo, [0, 1],
                               memory_budget=2**30)
        free = train_lockstep(config(algo, 200, eval_every=100), algo, [0, 1])
        assert [_strip(c) for c in loose] == [_strip(c) for c in free]


def test_algorithms_outside_the_engine_are_refused_clearly():
    with pytest.raises(ValueError, match="process engine"):
        train_lockstep(config("ql", 100), "dqn", [0])


def test_progress_and_empty_seed_list():
    seen = []
    cfg = config("ql", 600, eval_every=200, eval_episodes=1)
    train_lockstep(cfg, "ql", [0, 1], progress=seen.append)
    assert seen == [200, 400, 600]
    assert train_lockstep(cfg, "ql", []) == []


# ---------------------------------------------------------------- other environments
def office_config(spec: str, env_id: str, algo: str, steps: int, eval_every: int,
                  eval_episodes: int) -> ExperimentConfig:
    path = ROOT / "specs" / "officeworld" / spec
    preset = get_preset("reward-machines")
    return ExperimentConfig(str(path), path.read_text(), env_id, (algo,), preset.name,
                            {algo: preset.hyper(algo).to_dict()}, steps, 1,
                            eval_every=eval_every, eval_episodes=eval_episodes)


def test_generic_env_fallback_gives_the_batched_envs_curves():
    """OfficeWorldMail through ordinary gymnasium instances: the same curves, exactly."""
    cfg = office_config("mail_coffee.cra", "OfficeWorldMail-v0", "cql", 1200, 400, 1)
    fast = train_lockstep(cfg, "cql", [0, 1])
    slow = train_lockstep(cfg, "cql", [0, 1], batched_env=False)
    assert [_strip(c) for c in fast] == [_strip(c) for c in slow]
    assert fast[0]["agent"]["configurations"] > 1


@pytest.mark.slow
def test_crm_rs_solves_officeworld_coffee():
    """Task t1 (reward_machines preset): CRM+RS needs ~8,100 steps today."""
    cfg = office_config("rm_t1_coffee.cra", "OfficeWorld-v0", "crm+rs", 14_000, 1000, 2)
    curves = train_lockstep(cfg, "crm+rs", range(3))
    solved = [c["steps_to_solve"] for c in curves]
    assert sum(s is not None for s in solved) >= 2, solved


@pytest.mark.slow
def test_hrm_solves_officeworld_coffee():
    """Task t1 (reward_machines preset): HRM needs ~14,400 steps today."""
    cfg = office_config("rm_t1_coffee.cra", "OfficeWorld-v0", "hrm", 16_000, 1000, 2)
    curves = train_lockstep(cfg, "hrm", range(3))
    solved = [c["steps_to_solve"] for c in curves]
    assert sum(s is not None for s in solved) >= 2, solved


# ---------------------------------------------------------------- float32 Q (q_dtype)
def test_q_dtype_is_a_typed_choice_and_float64_by_default():
    from cra_lang.rl.presets import TABULAR_SCHEMA, TabularHyper

    param = TABULAR_SCHEMA["q_dtype"]
    assert param.parse("float32") == "float32"
    with pytest.raises(ValueError, match="one of float64, float32"):
        param.parse("float16")
    with pytest.raises(ValueError):
        TabularHyper(q_dtype="half")
    assert "q_dtype" not in TabularHyper().to_dict()  # old experiment identities unchanged
    assert TabularHyper(q_dtype="float32").to_dict()["q_dtype"] == "float32"


@pytest.mark.parametrize("algo", ["cql", "crm", "hcra"])
def test_float32_q_halves_the_tables_and_still_learns(algo):
    cfg64, cfg32 = config(algo, 3000), config(algo, 3000, q_dtype="float32")
    m64, m32 = memory_model(cfg64, algo), memory_model(cfg32, algo)
    assert m32.per_seed < 0.6 * m64.per_seed
    setup = build_setup(cfg32, algo)
    venv = make_vector_env("LetterWorld-v0", {}, 2)
    cls = LockstepHierarchical if setup.hierarchical else LockstepQ
    engine = cls(setup, [0, 1], venv, cfg32.steps)
    tables = [engine.q_opt, engine.q_high] if setup.hierarchical else [engine.q_store]
    assert all(t.dtype == np.float32 for t in tables)
    curves = train_lockstep(cfg32, algo, [0, 1])
    assert all(c["agent"]["q_bytes"] > 0 for c in curves)
    if algo != "hcra":  # CQL/CRM solve anbcn within 3,000 steps in float64 (test above)
        assert all(c["steps_to_solve"] is not None for c in curves)


def test_float32_results_do_not_depend_on_batching():
    cfg = config("cql", 1500, q_dtype="float32")
    together = train_lockstep(cfg, "cql", range(4))
    alone = train_lockstep(cfg, "cql", [2])
    assert _strip(together[2]) == _strip(alone[0])
