"""Per-seed replay buffers of the deep lockstep trainer, stacked in one set of tensors.

Seed k's buffer is row k of every tensor.  An env step adds N rows per seed (`rows.Rows`), all
sharing the step's ground observations, so the buffer keeps the ground observation pair once
per step and per row only the machine parts (state ids and counters, small integers), the
reward and the terminal flag: ~40 bytes a row instead of SB3's 2 x 4 x obs_dim (CDQN on
PuckWorld adds 33 rows a step).  A sampled batch is encoded into product observations (ground,
one-hot state, counters / scale: `CRAEnv`'s Appendix C layout) on the device.

The ring holds whole env steps: capacity = the row budget // N steps.  SB3's flat ring may
split one step's rows at the wrap-around; this one drops a step's rows together.  Rows are
sampled uniformly from everything stored, as SB3's `ReplayBuffer.sample`.

`done` is the machine-terminal flag only: SB3 stores done = terminal or truncated with
timeout = truncated and not terminal and trains on done * (1 - timeout), which is terminal.

With action repeat or n-step returns (`segments`) a row spans several env steps and carries
its own bootstrap discount γ^m: `discounts=True` keeps it as a fourth reward column, and
`sample(with_discount=True)` returns it.  One slot is then one decision, not one env step.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import torch

from cra_lang.rl.deep.rows import Rows
from cra_lang.rl.encoding import CounterCode

Encoder = Callable[[torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]
"""(ground (..., G), row ids (...), counters (..., k)) -> network inputs (..., D)."""


class CounterColumns:
    """`cra_lang.rl.encoding.CounterCode` on the device: one-hot or thermometer columns.

    One gather of the code's table (a row per counter value, nonzero only in its counter's
    columns) and a sum over the counters: exactly `CounterCode.encode`'s float32 columns.
    """

    def __init__(self, code: CounterCode, device: torch.device | str = "cpu"):
        rows, first = code.table()
        self.rows = torch.as_tensor(rows, device=device)
        self.low = torch.as_tensor(code.low, device=device)
        self.high = torch.as_tensor(code.high, device=device)
        self.first = torch.as_tensor(first, device=device)
        self.width = code.width

    def __call__(self, c: torch.Tensor) -> torch.Tensor:
        """(..., width) float32 columns of counters (..., k), clipped to their range."""
        c = c.to(torch.int64)
        index = torch.minimum(torch.maximum(c, self.low), self.high) - self.low + self.first
        return self.rows[index].sum(dim=-2)


def encode_product(ground: torch.Tensor, u: torch.Tensor, c: torch.Tensor, eye: torch.Tensor,
                   scale: float, columns: CounterColumns | None = None) -> torch.Tensor:
    """Product observations (..., G + |U| + k): ground, one-hot state, counters / scale
    (or the counters' one-hot / thermometer `columns`)."""
    parts = [ground, eye[u]]
    if columns is not None:
        parts.append(columns(c))
    elif c.shape[-1]:
        parts.append(c.to(torch.float32) / np.float32(scale))
    return torch.cat(parts, dim=-1)


# logical column -> (stored column, index along its pair axis): columns that are always read
# together share one tensor, so a sampled batch costs one `index_select` per stored column
FIELDS = {"ground": ("grounds", 0), "next_ground": ("grounds", 1), "action": ("action", None),
          "src_u": ("ids", 0), "dst_u": ("ids", 1), "src_c": ("counters", 0),
          "dst_c": ("counters", 1), "reward": ("rd", 0), "done": ("rd", 1),
          "real": ("rd", 2), "discount": ("rd", 3)}


class StackedReplay:
    """K ring buffers of `capacity` env steps x `n` rows each (see the module doc).

    On the CPU the tensors are views of numpy arrays, so adding a step is a few numpy slice
    writes; on a GPU each step's arrays are copied to the device.  Sampling reads rows through
    flat `index_select`s (one per column).  `encoder` replaces the product encoding of
    (ground, src_u / dst_u, src_c / dst_c), e.g. with the option network's inputs, where the
    "state" columns hold option ids.  `action_dim` > 0 stores float actions (K, cap, A) (SAC's
    actions, scaled to [-1, 1]) instead of one discrete action per step.  `columns` encodes
    the counters as one-hot / thermometer columns instead of counters / scale.  `discounts` stores
    each row's bootstrap discount (`rows.Rows.discount`, rows spanning several env steps).
    """

    def __init__(self, k: int, capacity: int, n: int, ground_dim: int, n_states: int,
                 n_counters: int, scale: float, device: torch.device | str = "cpu",
                 host_arrays: bool | None = None, encoder: Encoder | None = None,
                 action_dim: int = 0, discounts: bool = False,
                 columns: CounterColumns | None = None):
        self.k, self.cap, self.n = k, max(1, int(capacity)), n
        self.n_states, self.n_counters, self.scale = n_states, n_counters, float(scale)
        self.device = torch.device(device)
        # numpy-backed columns on the CPU; device tensors elsewhere (False forces the device
        # path on the CPU, which is how the tests cover it without a GPU)
        self.cpu = self.device.type == "cpu" if host_arrays is None else host_arrays
        step, row = (k, self.cap), (k, self.cap, n)
        self.cols: dict[str, torch.Tensor] = {}
        self.host: dict[str, np.ndarray] = {}
        for name, shape, dt in (
                ("grounds", (*step, 2, ground_dim), np.float32),  # ground, next ground
                ("action", (*step, action_dim), np.float32) if action_dim else
                ("action", step, np.int64),
                ("ids", (*row, 2), np.int64),  # source, successor state (or option) ids
                ("counters", (*row, 2, n_counters), np.int16),  # source, successor counters
                # reward, done, real (rows.Rows.real)[, discount (rows.Rows.discount)]
                ("rd", (*row, 4 if discounts else 3), np.float32)):
            if self.cpu:
                self.host[name] = np.zeros(shape, dtype=dt)
                self.cols[name] = torch.from_numpy(self.host[name])
            else:
                self.cols[name] = torch.zeros(shape, dtype=getattr(torch, np.dtype(dt).name),
                                              device=self.device)
        self.eye = torch.eye(n_states, dtype=torch.float32, device=self.device)
        self.encoder = encoder
        self.columns = columns  # the counters' one-hot / thermometer columns (None: scaled)
        self.discounts = discounts
        self.step_base = torch.arange(k, device=self.device)[:, None] * self.cap
        self.row_base = self.step_base * n
        self.pos, self.steps = 0, 0
        self.rows_added = 0
        self.reward_added = np.zeros(k)

    def size(self) -> int:
        """Rows stored per seed."""
        return min(self.steps, self.cap) * self.n

    def add(self, ground: np.ndarray, action: np.ndarray, next_ground: np.ndarray,
            rows: Rows) -> None:
        """One env step of every seed: ground (K, G), action (K,), next ground, rows (K, N)."""
        p = self.pos
        values = {"ground": ground, "next_ground": next_ground, "action": action,
                  "src_u": rows.src_u, "dst_u": rows.dst_u, "src_c": rows.src_c,
                  "dst_c": rows.dst_c, "reward": rows.reward, "done": rows.terminal,
                  "real": 1.0 if rows.real is None else rows.real}
        if self.discounts:
            if rows.discount is None:
                raise ValueError("this replay stores per-row discounts; the rows have none")
            values["discount"] = rows.discount
        for name, v in values.items():
            col, j = FIELDS[name]
            at = (slice(None), p) if j is None else (
                (slice(None), p, j) if col == "grounds" else (slice(None), p, slice(None), j))
            if self.cpu:
                self.host[col][at] = v
            else:
                dst = self.cols[col]
                # a scalar or a (read-only) broadcast view, as one writable contiguous array
                host = np.array(np.broadcast_to(v, dst[at].shape))
                dst[at] = torch.from_numpy(host).to(self.device, dst.dtype)
        self.pos = (p + 1) % self.cap
        self.steps += 1
        self.rows_added += self.n
        self.reward_added += rows.reward.sum(axis=1)

    def encode(self, ground: torch.Tensor, u: torch.Tensor, c: torch.Tensor) -> torch.Tensor:
        """Network inputs (K, B, D): product observations unless an `encoder` was given."""
        if self.encoder is not None:
            return self.encoder(ground, u, c)
        return encode_product(ground, u, c, self.eye, self.scale, self.columns)

    def sample(self, index: torch.Tensor | np.ndarray, with_real: bool = False,
               with_discount: bool = False) -> tuple[torch.Tensor, ...]:
        """(obs, action, reward, next_obs, done) of rows `index` (K, B) in [0, size()), and
        with `with_real` the rows' real flags (1.0 where the source was the env's own
        configuration) after them; with `with_discount` the rows' bootstrap discounts last.

        A numpy `index` has its flat row and step positions computed in numpy (cheaper than
        torch's per-op cost on these small arrays).
        """
        k, b = index.shape
        if isinstance(index, np.ndarray):
            base = np.arange(k, dtype=np.int64)[:, None] * self.cap
            step = torch.from_numpy((base + index // self.n).reshape(-1)).to(self.device)
            row = torch.from_numpy((base * self.n + index).reshape(-1)).to(self.device)
        else:
            step = (self.step_base + index // self.n).reshape(-1)
            row = (self.row_base + index).reshape(-1)
        c = self.cols

        def per_step(name: str) -> torch.Tensor:
            col = c[name]
            return col.view(k * self.cap, *col.shape[2:]).index_select(0, step).view(
                k, b, *col.shape[2:])

        def per_row(name: str) -> torch.Tensor:
            col = c[name]
            return col.view(k * self.cap * self.n, *col.shape[3:]).index_select(0, row).view(
                k, b, *col.shape[3:])

        g, ids, cnt, rd = per_step("grounds"), per_row("ids"), per_row("counters"), per_row("rd")
        both = self.encode(g, ids, cnt)  # (K, B, 2, D): observation and next observation
        obs, nxt = both[:, :, 0].contiguous(), both[:, :, 1].contiguous()
        out = (obs, per_step("action"), rd[..., 0], nxt, rd[..., 1])
        if with_real:
            out += (rd[..., 2],)
        if with_discount:
            out += (rd[..., 3],)
        return out


__all__ = ["CounterColumns", "Encoder", "StackedReplay", "encode_product"]
