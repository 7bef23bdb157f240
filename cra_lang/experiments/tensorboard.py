"""TensorBoard event files from the seed curves: every trainer's runs in TensorBoard's own UI.

Events are written from a run's curve file (`<algo>/seed_<k>.json`) once it is saved, so every
trainer gets them alike (tabular: lockstep and process engines; deep: the lockstep trainer and
SB3), and TensorBoard shows the curve file value for value.  Each run is one file,

    DIR/<algo>/seed_<k>/events.out.tfevents.cra-lang      (TensorBoard's run: <algo>/seed_<k>)

written atomically under a fixed name, so writing it again (`cra train --resume
--tensorboard`) replaces it instead of doubling the points.

The file is TensorBoard's protobufs (`tensorboard.compat.proto`, the only dependency: no torch,
so a tabular run never imports it) in TFRecord framing: length, masked CRC-32C of the length,
the data, masked CRC-32C of the data.  Scalars are 0-d float64 tensors carrying the scalars
plugin's metadata (what TF2's `tf.summary.scalar` writes), not float32 `simple_value`s, so the
numbers read back are the curve's exactly.
"""

from __future__ import annotations

import os
import struct
import tempfile
from pathlib import Path
from typing import Any

EVENTS_NAME = "events.out.tfevents.cra-lang"
DIRNAME = "tensorboard"  # the default log directory inside an experiment's --out

SERIES = {  # tag -> the curve's per-evaluation list it plots (None entries are skipped)
    "greedy/success": "success",
    "greedy/return": "eval_return",
    "greedy/length": "eval_length",
    "greedy/success_length": "eval_success_length",
    "train/return": "train_return",
    "train/success": "train_success",
    "train/episodes": "episodes",
    "train/reward_flux": "flux",
    "time/wall_s": "wall",
}
RUN = {  # tag -> the curve's one-number summary, written at the last evaluation's step
    "run/steps_to_solve": "steps_to_solve",  # unsolved: the budget (as the summaries count it)
    "run/solved": "steps_to_solve",  # 1 solved, 0 not
    "run/final_success": "final_success",
    "run/auc": "auc",
    "run/steps_per_second": "steps_per_second",
}


# ------------------------------------------------------------------------ TFRecord framing
def _crc_table() -> list[int]:
    table = []
    for i in range(256):
        c = i
        for _ in range(8):
            c = (c >> 1) ^ 0x82F63B78 if c & 1 else c >> 1  # CRC-32C (Castagnoli), reflected
        table.append(c)
    return table


_TABLE = _crc_table()


def crc32c(data: bytes) -> int:
    c = 0xFFFFFFFF
    for b in data:
        c = (c >> 8) ^ _TABLE[(c ^ b) & 0xFF]
    return c ^ 0xFFFFFFFF


def masked_crc32c(data: bytes) -> int:
    """The checksum TFRecord stores: CRC-32C rotated right by 15 bits plus a constant."""
    c = crc32c(data)
    return (((c >> 15) | (c << 17)) + 0xA282EAD8) & 0xFFFFFFFF


def record(data: bytes) -> bytes:
    header = struct.pack("<Q", len(data))
    return (header + struct.pack("<I", masked_crc32c(header)) + data
            + struct.pack("<I", masked_crc32c(data)))


# ------------------------------------------------------------------------ events
def run_dir(logdir: Path, algo: str, seed: int) -> Path:
    return logdir / algo / f"seed_{seed}"


def _scalar(summary_pb2: Any, tensor_pb2: Any, types_pb2: Any, tag: str, value: float) -> Any:
    meta = summary_pb2.SummaryMetadata(
        plugin_data=summary_pb2.SummaryMetadata.PluginData(plugin_name="scalars"))
    tensor = tensor_pb2.TensorProto(dtype=types_pb2.DT_DOUBLE, double_val=[float(value)])
    tensor.tensor_shape.SetInParent()  # a 0-d tensor: a scalar
    return summary_pb2.Summary.Value(tag=tag, metadata=meta, tensor=tensor)


def run_values(curve: dict[str, Any]) -> dict[str, float]:
    """The one-number tags of a run, as they are written."""
    solve = curve["steps_to_solve"]
    out = {"run/steps_to_solve": float(curve["steps"][-1] if solve is None else solve),
           "run/solved": 0.0 if solve is None else 1.0}
    for tag in ("run/final_success", "run/auc", "run/steps_per_second"):
        v = curve[RUN[tag]]
        if v is not None:
            out[tag] = float(v)
    return out


def events(curve: dict[str, Any], end_time: float) -> bytes:
    """The event file of one run's curve; `end_time` (Unix seconds) dates its last point."""
    from tensorboard.compat.proto import event_pb2, summary_pb2, tensor_pb2, types_pb2

    steps = curve["steps"]
    wall = curve.get("wall_time") or 0.0
    start = end_time - wall
    out = [record(event_pb2.Event(wall_time=start, file_version="brain.Event:2")
                  .SerializeToString())]
    for i, step in enumerate(steps):
        at = curve["wall"][i]
        # the deep trainers time no evaluation: their points are spread over the run's time
        when = start + (at if at is not None else wall * step / max(steps[-1], 1))
        values = [_scalar(summary_pb2, tensor_pb2, types_pb2, tag, curve[key][i])
                  for tag, key in SERIES.items() if curve[key][i] is not None]
        if i == len(steps) - 1:
            values += [_scalar(summary_pb2, tensor_pb2, types_pb2, tag, v)
                       for tag, v in run_values(curve).items()]
        ev = event_pb2.Event(wall_time=when, step=int(step),
                             summary=summary_pb2.Summary(value=values))
        out.append(record(ev.SerializeToString()))
    return b"".join(out)


def write_run(logdir: Path, curve: dict[str, Any], end_time: float) -> Path:
    """Write (or replace, atomically) the event file of one run; returns its path."""
    folder = run_dir(logdir, curve["algo"], int(curve["seed"]))
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / EVENTS_NAME
    data = events(curve, end_time)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".cra-tb-", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


# ------------------------------------------------------------------------ from the curve files
def log_saved(out: Path, logdir: Path, algo: str, seeds: tuple[int, ...] | list[int]) -> int:
    """Write the events of these runs from their saved curve files; returns how many (a curve
    file that is missing or incomplete has no events)."""
    from cra_lang.experiments.results import curve_path, read_curve

    n = 0
    for seed in seeds:
        path = curve_path(out, algo, seed)
        curve = read_curve(path, "no TensorBoard events for it")
        if curve is not None:
            write_run(logdir, curve, path.stat().st_mtime)
            n += 1
    return n


def log_missing(algos: tuple[str, ...], seeds: list[int], out: Path, logdir: Path) -> int:
    """Events for the finished runs that have none yet (runs finished before --tensorboard was
    given, or by another `cra train`); returns how many were written."""
    n = 0
    for algo in algos:
        todo = [s for s in seeds if not (run_dir(logdir, algo, s) / EVENTS_NAME).exists()]
        n += log_saved(out, logdir, algo, todo)
    return n
