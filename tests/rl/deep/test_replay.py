"""StackedReplay: rows come back as written, encoded as CRAEnv encodes them, on both storages."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from cra_lang.rl.deep.replay import StackedReplay  # noqa: E402
from cra_lang.rl.deep.rows import Rows  # noqa: E402


def _step(rng: np.random.Generator, k: int, n: int) -> tuple:
    rows = Rows(rng.integers(0, 5, (k, n)), rng.integers(0, 11, (k, n, 3)),
                rng.integers(0, 5, (k, n)), rng.integers(0, 11, (k, n, 3)),
                rng.normal(size=(k, n)), rng.random((k, n)) < 0.2)
    return (rng.random((k, 12)).astype(np.float32), rng.integers(0, 5, k),
            rng.random((k, 12)).astype(np.float32), rows)


@pytest.mark.parametrize("host", [True, False])
def test_rows_come_back_encoded_and_the_ring_wraps(host: bool) -> None:
    rng = np.random.default_rng(0)
    k, n, cap = 2, 4, 5
    buf = StackedReplay(k, cap, n, 12, 5, 3, 10.0, "cpu", host_arrays=host)
    steps = [_step(rng, k, n) for _ in range(7)]  # 7 steps into 5 slots: steps 0, 1 dropped
    for s in steps:
        buf.add(*s)
    assert buf.size() == cap * n
    index = torch.tensor([[0, 7, 19], [3, 12, 5]])  # row = slot * n + j
    obs, act, rew, nxt, done = buf.sample(index)
    for lane in range(k):
        for b, i in enumerate(index[lane].tolist()):
            slot, j = divmod(i, n)
            g, a, g2, rows = steps[slot + cap if slot + cap < len(steps) else slot]
            want = np.concatenate([g[lane], np.eye(5)[rows.src_u[lane, j]],
                                   rows.src_c[lane, j] / np.float32(10.0)])
            np.testing.assert_allclose(obs[lane, b].numpy(), want, rtol=1e-6)
            want_next = np.concatenate([g2[lane], np.eye(5)[rows.dst_u[lane, j]],
                                        rows.dst_c[lane, j] / np.float32(10.0)])
            np.testing.assert_allclose(nxt[lane, b].numpy(), want_next, rtol=1e-6)
            assert act[lane, b] == a[lane]
            assert rew[lane, b] == pytest.approx(rows.reward[lane, j], rel=1e-6)
            assert done[lane, b] == float(rows.terminal[lane, j])


def test_real_flags_are_stored_and_sampled() -> None:
    """`Rows.real` comes back with `with_real`; rows without it (the option layer's) read as
    real, and the default sample is the five columns it always was."""
    rng = np.random.default_rng(2)
    buf = StackedReplay(1, 4, 3, 12, 5, 3, 10.0, "cpu")
    g, a, g2, rows = _step(rng, 1, 3)
    rows.real = np.array([[False, True, False]])
    buf.add(g, a, g2, rows)
    buf.add(*_step(rng, 1, 3))  # real None: every row real
    index = np.array([[0, 1, 2, 3, 4, 5]])
    assert len(buf.sample(index)) == 5
    real = buf.sample(index, with_real=True)[5]
    assert real.tolist() == [[0.0, 1.0, 0.0, 1.0, 1.0, 1.0]]


@pytest.mark.parametrize("host", [True, False])
def test_discounts_and_counter_columns_on_both_storages(host: bool) -> None:
    """Rows spanning several env steps keep their discount (a fourth reward column), and the
    one-hot / thermometer counter columns encode on the device path as on the host path."""
    from cra_lang import load_machine
    from cra_lang.rl.deep.replay import CounterColumns
    from cra_lang.rl.encoding import CounterCode

    code = CounterCode.of(load_machine("specs/puckworld/t1t2t3_sparse.cra"), "thermometer")
    rng = np.random.default_rng(3)
    buf = StackedReplay(2, 4, 3, 12, 5, 3, 10.0, "cpu", host_arrays=host, discounts=True,
                        columns=CounterColumns(code))
    steps = [_step(rng, 2, 3) for _ in range(3)]
    for g, a, g2, rows in steps:
        rows.discount = rng.random((2, 3))
        buf.add(g, a, g2, rows)
    index = np.array([[0, 4, 8], [2, 3, 7]])
    obs, _, _, nxt, _, disc = buf.sample(index, with_discount=True)
    for lane in range(2):
        for b, i in enumerate(index[lane].tolist()):
            slot, j = divmod(i, 3)
            g, _, g2, rows = steps[slot]
            assert disc[lane, b] == np.float32(rows.discount[lane, j])
            want = np.concatenate([g[lane], np.eye(5)[rows.src_u[lane, j]],
                                   code.encode(rows.src_c[lane, j])])
            np.testing.assert_array_equal(obs[lane, b].numpy(), want.astype(np.float32))
            np.testing.assert_array_equal(nxt[lane, b, -30:].numpy(),
                                          code.encode(rows.dst_c[lane, j]))
    with pytest.raises(ValueError, match="per-row discounts"):
        buf.add(*_step(rng, 2, 3))
