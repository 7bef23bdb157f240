"""The batched environments equal the single gymnasium environments, step by step."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import cra_lang.envs  # noqa: F401  (registers the ids)
from cra_lang.envs.vector import (
    GenericVectorEnv,
    VectorLetterWorld,
    VectorLetterWorldMarkov,
    VectorOfficeWorld,
    VectorOfficeWorldMail,
    label_mask,
    make_vector_env,
    mask_labels,
)

CASES = [
    ("LetterWorld-v0", {}, VectorLetterWorld),
    ("LetterWorld-v0", {"n_min": 1, "n_max": 5, "max_steps": 30, "b_cell": (0, 2)},
     VectorLetterWorld),
    ("LetterWorldMarkov-v0", {"max_steps": 40}, VectorLetterWorldMarkov),
    ("OfficeWorld-v0", {"max_steps": 60}, VectorOfficeWorld),
    ("OfficeWorldMail-v0", {"max_steps": 80, "mail_min": 0, "mail_max": 3},
     VectorOfficeWorldMail),
]


def _singles(env_id, kwargs, n):
    return [gym.make(env_id, **kwargs).unwrapped for _ in range(n)]


def _compare_run(env_id, kwargs, vec, seeds, steps, rng, biased=False):
    """Drive the batch and one single env per lane with the same actions; compare all."""
    singles = _singles(env_id, kwargs, len(seeds))
    obs = vec.reset(seeds=seeds)
    for i, env in enumerate(singles):
        o, info = env.reset(seed=seeds[i])
        assert obs[i] == o
        assert vec.task[i] == info.get("n", info.get("mail", -1))
    resets = 0
    for _ in range(steps):
        if biased:  # walk towards the left half more often so letters are hit
            actions = rng.choice(4, size=len(seeds), p=[0.2, 0.2, 0.2, 0.4])
        else:
            actions = rng.integers(0, 4, size=len(seeds))
        obs, labels, term, trunc = vec.step(actions)
        # an episode also ends at random here, as a reward machine would end it
        done = trunc | term | (rng.random(len(seeds)) < 0.02)
        for i, env in enumerate(singles):
            o, r, te, tr, info = env.step(int(actions[i]))
            assert (obs[i], bool(term[i]), bool(trunc[i])) == (o, te, tr)
            assert mask_labels(labels[i], vec.propositions) == info["labels"]
            assert r == 0.0 and "features" not in info
        if done.any():
            obs = vec.reset(mask=done)
            for i in np.flatnonzero(done):
                o, info = singles[i].reset()
                assert obs[i] == o
                assert vec.task[i] == info.get("n", info.get("mail", -1))
                resets += 1
    return resets


@pytest.mark.parametrize(("env_id", "kwargs", "cls"), CASES)
def test_batched_equals_single_step_by_step(env_id, kwargs, cls):
    vec = make_vector_env(env_id, kwargs, 6)
    assert type(vec) is cls
    rng = np.random.default_rng(3)
    resets = _compare_run(env_id, kwargs, vec, [0, 1, 2, 7, 11, 123], 400, rng, biased=True)
    assert resets > 20  # resets (and their N / mail draws) were exercised


@pytest.mark.parametrize(("env_id", "kwargs", "cls"), CASES)
def test_masked_steps_and_lane_resets_equal_single_envs(env_id, kwargs, cls):
    """Evaluation steps (a random subset of lanes moves) and the training loop's lane resets
    (`reset_lanes`) keep every lane equal to its single env, truncation included."""
    vec = make_vector_env(env_id, kwargs, 5)
    seeds = [3, 4, 5, 6, 8]
    singles = _singles(env_id, kwargs, 5)
    obs = vec.reset(seeds=seeds)
    for i, env in enumerate(singles):
        assert obs[i] == env.reset(seed=seeds[i])[0]
    rng = np.random.default_rng(5)
    truncations = 0
    for step in range(600):
        actions = rng.choice(4, size=5, p=[0.2, 0.2, 0.2, 0.4])
        mask = rng.random(5) < 0.7 if step % 2 else None
        obs, labels, term, trunc = vec.step(actions, mask=mask)
        moved = np.arange(5) if mask is None else np.flatnonzero(mask)
        for i in moved:
            o, _, te, tr, info = singles[i].step(int(actions[i]))
            assert (obs[i], bool(term[i]), bool(trunc[i])) == (o, te, tr)
            assert mask_labels(labels[i], vec.propositions) == info["labels"]
        assert not trunc[np.setdiff1d(np.arange(5), moved)].any()
        done = np.flatnonzero(trunc | (rng.random(5) < 0.02))
        truncations += int(trunc.sum())
        if done.size:
            first = vec.reset_lanes(done)
            for k, i in enumerate(done):
                o, info = singles[i].reset()
                assert first[k] == o and vec.task[i] == info.get("n", info.get("mail", -1))
            assert vec.t[done].tolist() == [0] * done.size
    assert truncations > 0 or "max_steps" not in kwargs


def test_letterworld_labels_are_exercised():
    """The random walk really observes A, B and C (else the equality test proves little)."""
    vec = make_vector_env("LetterWorld-v0", {"max_steps": 1000}, 16)
    vec.reset(seeds=list(range(16)))
    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(600):
        _, labels, _, _ = vec.step(rng.integers(0, 4, size=16))
        seen.update(labels.tolist())
    assert {0, 1, 2, 4} <= seen  # none, A, B, C


def test_seeded_reset_reproduces_single_draws_and_stream():
    """A seeded lane draws like reset(seed=), then continues that generator like reset()."""
    kwargs = {"n_min": 1, "n_max": 9}
    vec = make_vector_env("LetterWorld-v0", kwargs, 3)
    env = gym.make("LetterWorld-v0", **kwargs).unwrapped
    for _round in range(3):  # re-seeding uses the per-seed cache; the stream must not change
        vec.reset(seeds=[5, 6, 5])
        _, info = env.reset(seed=5)
        assert vec.task[0] == vec.task[2] == info["n"]
        for _ in range(20):
            vec.reset(mask=np.array([True, False, False]))
            _, info = env.reset()
            assert vec.task[0] == info["n"]


def test_options_fix_the_episode_parameter():
    vec = make_vector_env("LetterWorld-v0", {}, 2)
    vec.reset(seeds=[0, 1], options={"n": 3})
    assert vec.task.tolist() == [3, 3]
    mail = make_vector_env("OfficeWorldMail-v0", {}, 2)
    obs = mail.reset(seeds=[0, 1], options={"mail": 2})
    assert mail.task.tolist() == [2, 2] and (obs % 4 == 2).all()
    with pytest.raises(ValueError, match="mail must lie"):
        mail.reset(options={"mail": 9})


def test_masked_step_leaves_other_lanes_alone():
    vec = make_vector_env("OfficeWorld-v0", {}, 3)
    before = vec.reset(seeds=[0, 1, 2]).copy()
    mask = np.array([True, False, True])
    obs, labels, _, trunc = vec.step(np.array([1, 1, 1]), mask=mask)
    assert obs[1] == before[1] and labels[1] == 0 and not trunc[1]
    assert obs[0] == before[0] + 1 and vec.t.tolist() == [1, 0, 1]


def test_generic_fallback_wraps_any_labelled_env():
    """The fallback (here over a LetterWorld subclass) gives the single env's results."""
    from cra_lang.envs.letterworld import LetterWorld

    class Shifted(LetterWorld):
        pass

    def make():
        return Shifted(n_max=4, max_steps=25)

    vec = GenericVectorEnv(make, 4)
    ref = VectorLetterWorld(4, n_max=4, max_steps=25)
    rng = np.random.default_rng(1)
    seeds = [3, 4, 5, 6]
    a, b = vec.reset(seeds=seeds), ref.reset(seeds=seeds)
    assert (a == b).all() and (vec.task == ref.task).all()
    for _ in range(200):
        act = rng.integers(0, 4, size=4)
        ra, rb = vec.step(act), ref.step(act)
        for x, y in zip(ra, rb, strict=True):
            assert (x == y).all()
        done = ra[3]
        if done.any():
            assert (vec.reset(mask=done) == ref.reset(mask=done)).all()
            assert (vec.task == ref.task).all()


def test_label_mask_round_trip():
    props = ("a", "b", "c")
    assert label_mask(frozenset({"a", "c"}), props) == 0b101
    assert mask_labels(0b101, props) == frozenset({"a", "c"})


def test_an_n_sampler_is_drawn_episode_by_episode():
    """A callable sampler cannot be drawn ahead; its lanes still follow the single env."""
    def sampler(gen):
        return 1 + int(gen.random() < 0.5) + int(gen.random() < 0.25)

    kwargs = {"n_sampler": sampler}
    vec = VectorLetterWorld(2, **kwargs)
    singles = _singles("LetterWorld-v0", kwargs, 2)
    vec.reset(seeds=[8, 9])
    draws = [[e.reset(seed=s)[1]["n"]] for e, s in zip(singles, [8, 9], strict=True)]
    got = [[int(vec.task[0])], [int(vec.task[1])]]
    for _ in range(30):
        vec.reset()
        for i, e in enumerate(singles):
            draws[i].append(e.reset()[1]["n"])
            got[i].append(int(vec.task[i]))
    assert got == draws and len(set(got[0])) > 1
