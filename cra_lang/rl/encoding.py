"""How the machine's counters reach a network: `DeepHyper.counter_encoding` (issue 29).

Appendix C's product observation ends with the counters divided by their largest reachable
magnitude ("scaled", `CRAEnv(counter_scale=...)`): on PuckWorld `n == 0` and `n == 1` then
differ by 0.1 in one input, which a network must resolve to know whether a target is done.
For bounded counters two codes give each value its own columns instead:

* "onehot": one column per value of each counter's range, 1 at its value;
* "thermometer": one column per value above the range's low end, 1 up to its value (value
  low → all 0, low + j → j ones): neighbouring values share all but one column.

The range is each counter's [min, max] over the machine's reachable configurations (within
its horizon, `ReachableConfigurations`): a machine without a horizon, or with more reachable
configurations than that set allows, has no bound and is refused.  A value outside the range
(possible only past the horizon) is shown as the nearest end.  Counter i's columns follow
counter i − 1's, after the one-hot machine state, so an observation is
[ground | one-hot state | counter 0's columns | counter 1's | ...].

`CounterCode` is numpy (the product env, the SB3 path); the deep lockstep trainer encodes the
same table on its device (`rl/deep/replay.py: CounterColumns`), and tests check both agree and
decode back to the configuration.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cra_lang.machine.machine import Machine

ENCODINGS = ("scaled", "onehot", "thermometer")


class UnboundedCounters(ValueError):
    """A code with one column per value needs every counter bounded."""


@dataclass(frozen=True, eq=False)
class CounterCode:
    """One-hot or thermometer columns of bounded counters (see the module doc)."""

    kind: str  # "onehot" or "thermometer"
    low: np.ndarray  # (k,) int64: each counter's smallest reachable value
    high: np.ndarray  # (k,) int64: its largest

    def __post_init__(self) -> None:
        rows, first = self.table()
        object.__setattr__(self, "_rows", rows)
        object.__setattr__(self, "_first", first)

    @classmethod
    def of(cls, machine: Machine, kind: str) -> CounterCode:
        """The code of `machine`'s counters; UnboundedCounters when it has no finite
        reachable configuration set."""
        from cra_lang.machine.counterfactual import ReachableConfigurations

        if kind not in ENCODINGS[1:]:
            raise ValueError(f"unknown counter code {kind!r} ({', '.join(ENCODINGS[1:])})")
        k = machine.num_counters
        if k == 0:
            return cls(kind, np.zeros(0, np.int64), np.zeros(0, np.int64))
        try:
            reach = ReachableConfigurations(machine)
        except ValueError as err:
            raise UnboundedCounters(
                f"counter_encoding={kind} needs bounded counters, and machine "
                f"{machine.name!r} has no finite reachable configuration set ({err}); use "
                f"counter_encoding=scaled") from None
        c = np.asarray(reach.counters, dtype=np.int64).reshape(-1, k)
        return cls(kind, c.min(axis=0), c.max(axis=0))

    @property
    def sizes(self) -> np.ndarray:
        """Columns per counter: its number of values (one-hot), that minus one (thermometer)."""
        values = self.high - self.low + 1
        return values if self.kind == "onehot" else values - 1

    @property
    def width(self) -> int:
        return int(self.sizes.sum())

    @property
    def offsets(self) -> np.ndarray:
        """Each counter's first column (and its first row in `table`)."""
        return np.concatenate([[0], np.cumsum(self.sizes)[:-1]]).astype(np.int64)

    def table(self) -> tuple[np.ndarray, np.ndarray]:
        """(rows (Σ values, width) float32, first row per counter): counter i at value v is
        row first[i] + v − low[i], nonzero only in counter i's columns, so a configuration's
        columns are the sum of its counters' rows."""
        values = self.high - self.low + 1
        first = np.concatenate([[0], np.cumsum(values)[:-1]]).astype(np.int64)
        rows = np.zeros((int(values.sum()), self.width), dtype=np.float32)
        for i, (n, col) in enumerate(zip(values.tolist(), self.offsets.tolist(), strict=True)):
            for v in range(n):
                if self.kind == "onehot":
                    rows[first[i] + v, col + v] = 1.0
                else:
                    rows[first[i] + v, col:col + v] = 1.0
        return rows, first

    def index(self, counters: np.ndarray) -> np.ndarray:
        """Rows of `table` (..., k) for counter values (..., k), clipped to the range."""
        c = np.asarray(counters, dtype=np.int64)
        return np.clip(c, self.low, self.high) - self.low + self._first

    def encode(self, counters: np.ndarray) -> np.ndarray:
        """float32 columns (..., width) of counter values (..., k)."""
        return self._rows[self.index(counters)].sum(axis=-2, dtype=np.float32)

    def decode(self, columns: np.ndarray) -> np.ndarray:
        """Counter values (..., k) back from their columns (..., width)."""
        x = np.asarray(columns, dtype=np.float32)
        out = []
        for i, (n, col) in enumerate(zip(self.sizes.tolist(), self.offsets.tolist(),
                                         strict=True)):
            block = x[..., col:col + n]
            v = block.argmax(axis=-1) if self.kind == "onehot" else np.rint(block.sum(axis=-1))
            out.append(v.astype(np.int64) + self.low[i])
        if not out:
            return np.zeros((*x.shape[:-1], 0), dtype=np.int64)
        return np.stack(out, axis=-1)


def counter_code(machine: Machine, kind: str) -> CounterCode | None:
    """The code for `DeepHyper.counter_encoding` (None: "scaled", the product's own)."""
    if kind == "scaled":
        return None
    return CounterCode.of(machine, kind)


__all__ = ["ENCODINGS", "CounterCode", "UnboundedCounters", "counter_code"]
