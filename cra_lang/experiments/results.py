"""The experiment directory: config.json, one curve file per run, atomic writes, resume.

Layout::

    config.json            everything needed to re-run (spec text, env, preset, versions)
    <algo>/seed_<k>.json   one learning curve per run, written atomically (tmp + os.replace)
    <algo>/summary.json    mean and bootstrap 95% CI over seeds of the headline metrics
    summary.json           the per-algorithm summaries together

A run is finished when its curve file exists and is complete (`read_curve` checks the keys
every reader needs); `pending_runs` lists the others, so a killed experiment loses only the
runs in flight and a corrupt or truncated file is run again, with a warning.
"""

from __future__ import annotations

import json
import os
import sys
import tempfile
from numbers import Real
from pathlib import Path
from typing import Any

from cra_lang.experiments.config import ExperimentConfig, ExperimentError, merge_configs

# Per-evaluation lists every curve has (None entries where a family does not measure one).
CURVE_SERIES = ("steps", "success", "eval_return", "eval_length", "eval_success_length",
                "train_return", "train_success", "episodes", "wall", "flux")


def atomic_write_json(path: Path, data: Any) -> None:
    """Write JSON so that a reader (or a crash) sees the old file or the new one, never half."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(data, f, indent=1, allow_nan=True)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def curve_path(out: Path, algo: str, seed: int) -> Path:
    return out / algo / f"seed_{seed}.json"


def _is_num(v: Any, none_ok: bool = False) -> bool:
    return (v is None and none_ok) or (isinstance(v, Real) and not isinstance(v, bool))


def curve_problem(data: Any) -> str | None:
    """Why `data` is not a complete curve (what summarize, plot and table read), or None."""
    if not isinstance(data, dict):
        return "not a JSON object"
    if data.get("complete") is not True:
        return "not marked complete"
    missing = [k for k in ("algo", "seed", *CURVE_SERIES, "steps_to_solve", "final_success",
                           "auc", "steps_per_second", "agent") if k not in data]
    if missing:
        return f"missing {', '.join(missing)}"
    n = len(data["steps"]) if isinstance(data["steps"], list) else -1
    if n < 1 or any(not isinstance(data[k], list) or len(data[k]) != n for k in CURVE_SERIES):
        return "its per-evaluation lists are not lists of one length"
    if not all(_is_num(v) for v in (*data["steps"], *data["success"])):
        return "steps or success holds a non-number"
    if not (_is_num(data["final_success"]) and _is_num(data["auc"])
            and _is_num(data["steps_to_solve"], none_ok=True)
            and _is_num(data["steps_per_second"], none_ok=True)
            and isinstance(data["agent"], dict)):
        return "a summary field has the wrong type"
    return None


SKIPPED = "skipped (cra train --resume runs it again)"


def read_curve(path: Path, unusable: str = SKIPPED) -> dict[str, Any] | None:
    """The curve at `path`; None when absent, or when corrupt or incomplete (then a one-line
    warning on stderr ending in `unusable`, what the caller does about it)."""
    data: Any = None
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        problem = curve_problem(data)
    except FileNotFoundError:
        return None
    except OSError as err:
        problem = f"unreadable ({err.strerror})"
    except (ValueError, RecursionError):  # UnicodeDecodeError included
        problem = "not valid JSON"
    if problem is None:
        return data
    print(f"warning: {path}: {problem}; {unusable}", file=sys.stderr)
    return None


def prepare_out(config: ExperimentConfig, out: Path, resume: bool) -> ExperimentConfig:
    """Refuse another experiment's directory; write config.json; return the directory's config.

    With `resume` an experiment may be extended by more seeds or algorithms (config.json is
    rewritten to the union); anything else that differs is refused without touching the files.
    """
    if out.exists() and not out.is_dir():
        raise ExperimentError(f"--out {out} is a file, not a directory; choose another --out")
    cfg_path = out / "config.json"
    if cfg_path.exists():
        try:
            old = ExperimentConfig.from_dict(json.loads(cfg_path.read_text(encoding="utf-8")))
        except (ValueError, TypeError, KeyError) as err:
            raise ExperimentError(f"{cfg_path} is not a cra train config ({err}); "
                                  f"choose another --out") from None
        try:
            merged = merge_configs(old, config)
        except ExperimentError as err:
            raise ExperimentError(f"{out} holds another experiment ({err}); "
                                  f"choose another --out") from None
        if not resume:
            raise ExperimentError(f"{out} already holds this experiment; pass --resume to "
                                  f"finish or extend it, or choose another --out")
        if merged.identity() != old.identity():
            atomic_write_json(cfg_path, merged.to_dict())
        return merged
    if out.exists() and any(out.iterdir()) and not resume:
        raise ExperimentError(f"{out} exists and is not empty; choose another --out")
    atomic_write_json(cfg_path, config.to_dict())
    return config


def pending_runs(config: ExperimentConfig, out: Path) -> list[tuple[str, int]]:
    """This config's (algo, seed) runs without a complete curve file in `out`."""
    return [(a, s) for a in config.algos for s in config.run_seeds()
            if read_curve(curve_path(out, a, s), "running it again") is None]
