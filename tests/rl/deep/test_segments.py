"""Action repeat and n-step returns (cra_lang/rl/deep/segments.py), in both deep trainers.

What is pinned: a span's rows equal running each source configuration through the recorded
trajectory by hand (a reference written here, stepping `Machine.step` one configuration and
one label at a time); +RS spans telescope; the span machinery forced on at k = n = 1 trains
exactly what the one-step trainer trains; seed k alone equals seed k in a batch with k > 1 and
n > 1; the SB3 path's buffer rows equal the lockstep trainer's on the same trajectory; the
decision clock's schedule is SB3's with a frame-skipping env.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import pytest

pytest.importorskip("stable_baselines3")
import torch

from cra_lang import load_machine
from cra_lang.machine.counterfactual import ReachableConfigurations
from cra_lang.rl.deep.lockstep import build, run
from cra_lang.rl.deep.replay import StackedReplay
from cra_lang.rl.deep.segments import Decisions, SpanWindow
from cra_lang.rl.labels import LabelReader
from cra_lang.rl.presets import deep_hyper
from tests.rl.deep.puck_config import DENSE, SPARSE, config

PROPS = ("T1", "T2", "T3", "E")
GAMMA = 0.9


class Recorder:
    """The lockstep trainer's lanes, with every reset, step and features call recorded."""

    def __init__(self, env: Any):
        self.env, self.log = env, []
        self.actions: list[np.ndarray] = []  # each decision's actions (`recorded_run`)

    def __getattr__(self, name: str) -> Any:
        return getattr(self.env, name)

    def reset(self, seeds: Any = None, mask: Any = None) -> np.ndarray:
        obs = self.env.reset(seeds=seeds, mask=mask)
        k = obs.shape[0]
        self.log.append(("reset", np.ones(k, bool) if mask is None else mask.copy(), obs.copy()))
        return obs

    def step(self, actions: np.ndarray) -> tuple:
        out = self.env.step(actions)
        self.log.append(("step", *(np.array(x, copy=True) for x in out)))
        return out

    def features(self) -> dict[str, np.ndarray]:
        f = self.env.features()
        self.log.append(("features", {k: np.array(v) for k, v in f.items()}))
        return f


def recorded_run(algo: str, spec: str, repeat: int, n_step: int, decisions: int,
                 seeds: list[int], max_steps: int = 20, cfg: Any = None
                 ) -> tuple[Any, Recorder, list]:
    """A lockstep run with its env and replay writes recorded (no training: rows only)."""
    if cfg is None:
        cfg = config(algo, spec, repeat * decisions, max_steps=max_steps, action_repeat=repeat,
                     n_step=n_step, gamma=GAMMA, learning_starts=10 ** 6)
    cfg.eval_every = 10 ** 6
    agent = build(cfg, algo, seeds, torch.device("cpu"))
    agent.env = rec = Recorder(agent.env)
    act = agent.act

    def recording_act(*args: Any) -> np.ndarray:
        rec.actions.append(act(*args).copy())
        rec.log.append(("act",))
        return rec.actions[-1]

    agent.act = recording_act
    adds: list = []
    add = agent.replay.add

    def recording_add(ground, action, next_ground, rows) -> None:
        adds.append((ground.copy(), np.array(action), next_ground.copy(), rows))
        add(ground, action, next_ground, rows)

    agent.replay.add = recording_add
    run(agent, cfg.eval_every, 1, evaluate_runs=False)
    return agent, rec, adds


def lane_decisions(machine: Any, rec: Recorder, lane: int, repeat: int,
                   props: tuple[str, ...] = PROPS) -> list[dict]:
    """Lane `lane`'s decisions, read off the raw env log: the ground observation at each
    decision's start, the (label, features) of the env steps its episode went on for, the
    observation at its end, and whether (and how) the episode ended in it."""
    labels = LabelReader(machine)
    u, c = machine.initial()
    out: list[dict] = []
    log = list(rec.log)
    assert log[0][0] == "reset"
    obs = log[0][2][lane]
    pending: dict | None = None
    for at, ev in enumerate(log[1:], start=1):
        if ev[0] == "act":  # a decision starts
            if pending is not None:
                out.append(pending)
            pending = {"ground": obs, "steps": [], "ended": False, "ground_term": False,
                       "next_ground": obs}
            continue
        if ev[0] == "reset":
            if ev[1][lane]:
                obs = ev[2][lane]
                u, c = machine.initial()
            continue
        if ev[0] == "features":
            continue
        _, nxt, masks, gterm, trunc = ev
        feats = None
        if at + 1 < len(log) and log[at + 1][0] == "features":
            feats = {k: v[lane] for k, v in log[at + 1][1].items()}
        assert len(pending["steps"]) < repeat
        if pending["ended"]:  # the lane waits for the decision's end
            continue
        label = labels(frozenset(p for i, p in enumerate(props) if masks[lane] >> i & 1))
        pending["steps"].append((label, feats))
        u, c, _ = machine.step(u, c, label, feats)
        pending["next_ground"] = nxt[lane]
        if machine.terminal[u] or gterm[lane] or trunc[lane]:
            pending["ended"], pending["ground_term"] = True, bool(gterm[lane])
        obs = nxt[lane]
    out.append(pending)
    return out


def by_hand(machine: Any, sources: list[tuple[int, tuple[int, ...]]], steps: list,
            ground_term: bool, gamma: float) -> list[tuple]:
    """(next state, next counters, return, terminal, discount) of each source configuration
    stepped through `steps` one at a time, stopping where it terminates."""
    rows = []
    for u, c in sources:
        ret, disc, done = 0.0, 1.0, False
        for label, feats in steps:
            u, c, r = machine.step(u, tuple(c), label, feats)
            ret += disc * r
            disc *= gamma
            if machine.terminal[u]:
                done = True
                break
        rows.append((u, tuple(c), ret, done or ground_term, disc))
    return rows


def sources_of(algo: str, machine: Any, u: int, c: tuple[int, ...]) -> list[tuple]:
    """The row generator's sources, written out: every live reachable configuration (CDQN),
    every live state at the real counters (CRM-DQN), the real configuration (DQN)."""
    if algo.startswith("cdqn"):
        cfg = ReachableConfigurations(machine)
        return [(int(s), tuple(int(x) for x in cc)) for s, cc in zip(cfg.states, cfg.counters,
                                                                     strict=True)
                if not machine.terminal[s]]
    if algo.startswith("crm"):
        return [(s, c) for s in range(machine.num_states) if not machine.terminal[s]]
    return [(u, c)]


def check_by_hand(algo: str, machine: Any, rec: Recorder, adds: list, repeat: int,
                  n_step: int, decisions: int, props: tuple[str, ...] = PROPS) -> dict:
    """`adds` (the stored row sets) against the by-hand rows of the recorded trajectory."""
    assert len(adds) == decisions - n_step + 1  # one row set per decision from the n-th on
    seen = {"ended": False, "ground_term": False}
    for lane in range(adds[0][0].shape[0]):
        decs = lane_decisions(machine, rec, lane, repeat, props)
        assert len(decs) == decisions
        u, c = machine.initial()
        for j, (ground, action, next_ground, rows) in enumerate(adds):
            span = decs[j:j + n_step]
            cut = next((i for i, d in enumerate(span) if d["ended"]), n_step - 1)
            span = span[:cut + 1]
            seen["ended"] |= span[-1]["ended"]
            seen["ground_term"] |= span[-1]["ground_term"]
            steps = [tuple(s) for d in span for s in d["steps"]]
            want = by_hand(machine, sources_of(algo, machine, u, c), steps,
                           span[-1]["ground_term"], GAMMA)
            np.testing.assert_array_equal(ground[lane], decs[j]["ground"])
            assert action[lane] == rec.actions[j][lane]
            np.testing.assert_array_equal(next_ground[lane], span[-1]["next_ground"])
            got = [(int(rows.dst_u[lane, i]), tuple(int(x) for x in rows.dst_c[lane, i]),
                    float(rows.reward[lane, i]), bool(rows.terminal[lane, i]),
                    float(rows.discount[lane, i])) for i in range(rows.src_u.shape[1])]
            assert [g[:2] for g in got] == [w[:2] for w in want]
            assert [g[3] for g in got] == [w[3] for w in want]
            np.testing.assert_allclose([g[2] for g in got], [w[2] for w in want], rtol=1e-12,
                                       atol=1e-12)
            np.testing.assert_allclose([g[4] for g in got], [w[4] for w in want], rtol=1e-12)
            # the next decision's start: the configuration after this decision's own segment
            first = decs[j]
            if first["ended"]:
                u, c = machine.initial()
            else:
                for label, feats in first["steps"]:
                    u, c, _ = machine.step(u, tuple(c), label, feats)
    return seen


@pytest.mark.parametrize("algo,spec,repeat,n_step", [
    ("cdqn", DENSE, 3, 2), ("crm-dqn", DENSE, 4, 1), ("dqn", SPARSE, 1, 3),
    ("cdqn", SPARSE, 2, 3)])
def test_span_rows_equal_running_the_machine_by_hand(algo: str, spec: str, repeat: int,
                                                     n_step: int) -> None:
    """Every row the lockstep trainer stores is its source run by hand through the recorded
    labels and features of the decision's span (episodes ending inside segments included:
    20-step episodes, PuckWorld's collisions)."""
    decisions = 60 // repeat
    _, rec, adds = recorded_run(algo, spec, repeat, n_step, decisions, [3, 8])
    seen = check_by_hand(algo, load_machine(spec), rec, adds, repeat, n_step, decisions)
    assert seen["ended"]


def test_ground_terminations_inside_spans_end_every_row(tmp_path: Any) -> None:
    """A labelled CartPole that terminates every ~20 random steps (generic lanes): spans cut by
    a ground termination make every row terminal, by hand as in the trainer."""
    from tests.rl.deep.test_lockstep_generic import CART, CART_SPEC
    from tests.rl.deep.test_lockstep_generic import config as generic

    spec = tmp_path / "cart.cra"
    spec.write_text(CART_SPEC)
    repeat, n_step, decisions = 3, 2, 50
    cfg = generic("cdqn", spec, CART_SPEC, CART, repeat * decisions)
    cfg.hypers["cdqn"].update(action_repeat=repeat, n_step=n_step, gamma=GAMMA,
                              learning_starts=10 ** 6)
    agent, rec, adds = recorded_run("cdqn", "", repeat, n_step, decisions, [0, 1], cfg=cfg)
    seen = check_by_hand("cdqn", agent.machine, rec, adds, repeat, n_step, decisions,
                         tuple(agent.env.propositions))
    assert seen["ground_term"]


def test_shaped_spans_telescope() -> None:
    """+RS over a span adds γ^m Φ(x_m) − Φ(x_0) to the plain return (Φ = 0 on terminals)."""
    _, _, adds = recorded_run("cdqn", DENSE, 3, 2, 20, [1])
    shaped, _, adds_rs = recorded_run("cdqn+rs", DENSE, 3, 2, 20, [1])
    phi = shaped.gen.phi
    for (_, _, _, r0), (_, _, _, r1) in zip(adds, adds_rs, strict=True):
        np.testing.assert_array_equal(r0.dst_u, r1.dst_u)
        m = np.rint(np.log(r0.discount[0]) / np.log(GAMMA))
        want = (r0.reward[0] + GAMMA ** m * phi.phi(r0.dst_u[0], r0.dst_c[0])
                - phi.phi(r0.src_u[0], r0.src_c[0]))
        np.testing.assert_allclose(r1.reward[0], want, atol=1e-9)


@pytest.mark.parametrize("algo,spec", [("cdqn", SPARSE), ("crm-dqn+rs", DENSE), ("dqn", DENSE)])
def test_forced_span_path_at_k1_n1_equals_the_one_step_trainer(algo: str, spec: str) -> None:
    """The span machinery run at k = n = 1 stores the one-step trainer's rows (and a discount
    column of γ) and trains bit-identical networks: the machinery is the one-step trainer
    when its levers are off."""
    torch.set_num_threads(1)
    cfg = config(algo, spec, 240, learning_starts=40, train_freq=2, target_update_interval=30)
    one = build(cfg, algo, [0, 1], torch.device("cpu"))
    run(one, cfg.eval_every, cfg.eval_episodes)
    forced = build(cfg, algo, [0, 1], torch.device("cpu"))
    r, m = forced.replay, forced.machine
    forced.replay = StackedReplay(2, r.cap, r.n, forced.env.obs_dim, m.num_states,
                                  m.num_counters, r.scale, discounts=True)
    forced.window = SpanWindow(forced.gen, forced.hyper.gamma, 2, 1, forced.env.obs_dim)
    run(forced, cfg.eval_every, cfg.eval_episodes)
    assert one.updates > 0 and one.updates == forced.updates
    assert torch.equal(one.q.params, forced.q.params)
    assert torch.equal(one.q.target, forced.q.target)
    for col in ("ids", "counters", "grounds", "action"):
        assert torch.equal(one.replay.cols[col], forced.replay.cols[col])
    assert torch.equal(one.replay.cols["rd"], forced.replay.cols["rd"][..., :3])
    assert (forced.replay.cols["rd"][..., 3][:, :forced.replay.steps]
            == np.float32(cfg.hypers[algo]["gamma"])).all()


@pytest.mark.slow
@pytest.mark.parametrize("algo,spec", [("cdqn", SPARSE), ("crm-dqn+rs", DENSE), ("dqn", DENSE)])
def test_seed_alone_equals_seed_in_a_batch_with_repeat_and_n_step(algo: str, spec: str) -> None:
    torch.set_num_threads(1)
    cfg = config(algo, spec, 600, max_steps=50, learning_starts=40, train_freq=2,
                 target_update_interval=30, action_repeat=4, n_step=3)
    three = build(cfg, algo, [4, 5, 6], torch.device("cpu"))
    evals_three, _, _ = run(three, cfg.eval_every, cfg.eval_episodes)
    alone = build(cfg, algo, [5], torch.device("cpu"))
    evals_one, _, _ = run(alone, cfg.eval_every, cfg.eval_episodes)
    assert alone.updates > 0
    assert torch.equal(three.q.params[1], alone.q.params[0])
    assert torch.equal(three.q.target[1], alone.q.target[0])
    for (t, e3), (t1, e1) in zip(evals_three, evals_one, strict=True):
        assert t == t1
        for key in ("return", "success", "progress"):
            assert e3[key][1] == e1[key][0]
    assert not torch.equal(three.q.params[1], three.q.params[0])


@pytest.mark.parametrize("algo,spec,repeat,n_step", [
    ("cdqn", SPARSE, 3, 2), ("crm-dqn+rs", DENSE, 4, 2), ("dqn", DENSE, 2, 3),
    ("cdqn+rs", DENSE, 1, 3)])
def test_the_sb3_paths_rows_equal_the_lockstep_rows(algo: str, spec: str, repeat: int,
                                                    n_step: int) -> None:
    """The SB3 path's buffer (ActionRepeat + SpanGenerator), fed the trajectory the lockstep
    trainer took (its actions, PuckWorld's same seeded episodes), stores the lockstep
    trainer's rows, encoded: observations, actions, rewards, terminal flags and discounts."""
    from cra_lang.rl.deep.dqn import build_dqn
    from cra_lang.rl.deep.env import Products
    from cra_lang.rl.deep.segments import ActionRepeat
    from cra_lang.rl.registry import deep_variant

    machine = load_machine(spec)
    decisions = 72 // repeat
    _, rec, adds = recorded_run(algo, spec, repeat, n_step, decisions, [7], max_steps=30)
    preset = deep_hyper("smoke", action_repeat=repeat, n_step=n_step, gamma=GAMMA)
    model, gen_env = build_dqn(deep_variant(algo), machine, "PuckWorld-v0", preset, 0,
                               repeat * decisions, 1, {"max_steps": 30})
    buf = model.replay_buffer
    products = Products.of("PuckWorld-v0", machine, {"max_steps": 30})
    env = products.make()
    env = ActionRepeat(env, repeat, GAMMA) if repeat > 1 else env
    obs, _ = env.reset(seed=7)
    assert len(rec.actions) == decisions
    for a in (int(x[0]) for x in rec.actions):
        nxt, r, term, trunc, info = env.step(int(a))
        info["TimeLimit.truncated"] = trunc and not term
        buf.add(obs[None], nxt[None], np.array([[a]]), np.array([r]),
                np.array([term or trunc]), [info])
        obs = env.reset()[0] if term or trunc else nxt
    x, x_next, act, rew, done, timeout = buf.stored()
    disc = buf.stored_discounts()
    n = adds[0][3].src_u.shape[1]
    assert x.shape[0] == len(adds) * n
    for i, (ground, action, next_ground, rows) in enumerate(adds):
        s = slice(i * n, (i + 1) * n)
        np.testing.assert_array_equal(x[s], gen_env.encode(ground[0], rows.src_u[0],
                                                           rows.src_c[0]))
        np.testing.assert_array_equal(x_next[s], gen_env.encode(next_ground[0], rows.dst_u[0],
                                                                rows.dst_c[0]))
        assert (act[s, 0] == action[0]).all()
        np.testing.assert_allclose(rew[s], rows.reward[0].astype(np.float32), rtol=1e-6)
        np.testing.assert_array_equal(done[s], rows.terminal[0])
        assert not timeout[s].any()
        np.testing.assert_allclose(disc[s], rows.discount[0].astype(np.float32), rtol=1e-7)
    # episode ends inside spans were exercised: terminal rows, or spans cut short
    full = GAMMA ** (repeat * n_step)
    assert any(r.terminal.any() or (r.discount > full * (1 + 1e-9)).any() for *_, r in adds)


@pytest.mark.parametrize("repeat", [4, 3])
def test_the_decision_clocks_schedule_is_sb3s_with_a_frame_skipping_env(
        repeat: int, monkeypatch: pytest.MonkeyPatch) -> None:
    """SB3's own `learn` on the SB3 path's frame-skipping env (train calls with β gradient
    steps and |U|-scaled batches, target copies, ε after every decision) and the lockstep
    trainer's decision clock agree, decision by decision."""
    import stable_baselines3.dqn.dqn as sb3_dqn

    from cra_lang.rl.deep.dqn import build_dqn
    from cra_lang.rl.registry import deep_variant

    steps, hyper = 1200, {"learning_starts": 50, "train_freq": 3, "target_update_interval": 70,
                          "exploration_fraction": 0.5, "beta": 3, "action_repeat": repeat,
                          "n_step": 2}
    preset = deep_hyper("smoke", **hyper)
    dec = Decisions.of(preset, steps)
    model, _ = build_dqn(deep_variant("cdqn"), load_machine(SPARSE), "PuckWorld-v0", preset, 0,
                         steps)
    sb3: dict[str, list] = {"train": [], "target": []}
    model.train = lambda gradient_steps, batch_size: sb3["train"].append(
        (model.num_timesteps, gradient_steps, batch_size))

    def polyak(*args, **kwargs) -> None:
        if not sb3["target"] or sb3["target"][-1] != model.num_timesteps:
            sb3["target"].append(model.num_timesteps)

    monkeypatch.setattr(sb3_dqn, "polyak_update", polyak)
    model.learn(dec.total)
    cfg = config("cdqn", SPARSE, steps, **hyper)
    agent = build(cfg, "cdqn", [0], torch.device("cpu"))
    ours: dict[str, list] = {"train": [], "target": []}
    agent.train = lambda: ours["train"].append((d, agent.plan.gradient_steps, agent.plan.batch))
    agent.q.sync_target = lambda: ours["target"].append(d)
    for d in range(1, dec.total + 1):
        agent.replay.steps = d
        agent.after_step(d)
        assert agent.eps == pytest.approx(model.exploration_schedule(1.0 - d / dec.total))
    assert sb3["train"] and ours["train"] == [x for x in sb3["train"] if x[0] <= dec.total]
    assert ours["target"] == [t for t in sb3["target"] if t <= dec.total]
    # SB3's random actions while num_timesteps < learning_starts: ours while d <= that
    assert model.learning_starts == dec.learning_starts == -(-50 // repeat)
    assert dec.target_update_interval == -(-70 // repeat)


def test_decisions_convert_env_steps() -> None:
    h = replace(deep_hyper("a4-dense"), action_repeat=4)
    d = Decisions.of(h, 100_001)
    assert (d.total, d.learning_starts, d.target_update_interval, d.train_freq,
            d.eval_every) == (25_001, 250, 2_500, 4, 1_250)
    one = Decisions.of(deep_hyper("a4-dense"), 30_000)
    assert (one.total, one.learning_starts, one.target_update_interval, one.eval_every) == (
        30_000, 1000, 10_000, 5000)


# ------------------------------------------------------------------------ through `cra train`
def _train(tmp_path: Any, algo: str, *sets: str, env: str | None = None, engine: str = "auto",
           steps: int = 1602, name: str = "run") -> tuple[int, Any]:
    from cra_lang.cli.main import main
    from tests.rl.deep import toy

    spec = tmp_path / "press3.cra"
    spec.write_text(toy.SPEC)
    args = ["train", str(spec), "--env", env or toy.ENV_ID, "--algo", algo, "--preset", "smoke",
            "--steps", str(steps), "--seeds", "1", "--eval-every", "402", "--eval-episodes", "5",
            "--workers", "1", "--engine", engine, "--quiet", "--out", str(tmp_path / name)]
    for s in sets:
        args += ["--set", s]
    return main(args), tmp_path / name


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["lockstep", "process"])
def test_cra_train_learns_the_counting_task_with_action_repeat_and_n_step(
        tmp_path: Any, engine: str, capsys: pytest.CaptureFixture) -> None:
    """k = 3 (the press-three task needs A three times, so k must divide 3) and n = 2, CDQN,
    in both trainers: learnt, and recorded in config.json (left out at their defaults)."""
    import json

    code, out = _train(tmp_path, "cdqn", "action_repeat=3", "n_step=2", engine=engine)
    assert code == 0, capsys.readouterr().err
    curve = json.loads((out / "cdqn" / "seed_0.json").read_text())
    assert curve["steps"] == [0, 402, 804, 1206, 1608] or curve["steps"][-1] >= 1602
    assert curve["final_success"] >= 0.8
    hyper = json.loads((out / "config.json").read_text())["hypers"]["cdqn"]
    assert (hyper["action_repeat"], hyper["n_step"]) == (3, 2)
    code, out = _train(tmp_path, "cdqn", engine=engine, steps=30, name="plain")
    assert code == 0
    hyper = json.loads((out / "config.json").read_text())["hypers"]["cdqn"]
    assert "action_repeat" not in hyper and "n_step" not in hyper


@pytest.mark.parametrize("algo,sets,env,code,message", [
    ("hcra-dqn", ("action_repeat=2",), None, 1,
     "error: hcra-dqn: action_repeat and n_step are for dqn, crm-dqn, cdqn and their +rs "
     "variants: hcra-dqn's option layer learns from per-env-step rows"),
    ("hrm-dqn", ("n_step=3",), None, 1, "error: hrm-dqn: action_repeat and n_step are for"),
    ("c-sac", ("n_step=2",), "PressToyContinuous-v0", 1,
     "error: c-sac: action_repeat and n_step are for dqn, crm-dqn, cdqn and their +rs "
     "variants (not implemented for SAC)"),
    ("cdqn", ("action_repeat=0",), None, 2,
     "error: --set action_repeat='0': must be an integer in [1, 100]"),
    ("cdqn", ("n_step=x",), None, 2, "error: --set n_step='x': must be an integer in [1, 100]"),
])
def test_levers_are_refused_in_one_line(tmp_path: Any, capsys: pytest.CaptureFixture,
                                        algo: str, sets: tuple, env: str | None, code: int,
                                        message: str) -> None:
    got, _ = _train(tmp_path, algo, *sets, env=env, steps=20)
    err = capsys.readouterr().err.strip().splitlines()
    assert got == code and len(err) == 1 and err[0].startswith(message), err
