"""The experiment directory: config.json, one curve file per run, atomic writes, resume.

Layout::

    config.json            everything needed to re-run (spec text, env, preset, versions)
    <algo>/seed_<k>.json   one learning curve per run, written atomically (tmp + os.replace)
    curves.jsonl.xz        finished curves packed into one file (`cra pack`), if packed
    <algo>/summary.json    mean and bootstrap 95% CI over seeds of the headline metrics
    summary.json           the per-algorithm summaries together

A run is finished when its curve is complete, loose or packed (`load_curve` reads the loose
file, else the pack; `curve_problem` checks the keys every reader needs); `pending_runs` lists
the others, so a killed experiment loses only the runs in flight and a corrupt or truncated
file is run again, with a warning.  A pack is one xz-compressed JSON Lines file, one curve
per line sorted by (algorithm, seed): a study of a thousand runs is one file of a tenth the
size, which is how docs/results/ keeps its raw curves (readers and `--resume` read it as
they read the loose files; new runs of a resumed study are written loose, `cra pack` folds
them in).
"""

from __future__ import annotations

import json
import lzma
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
    """This config's (algo, seed) runs without a complete curve in `out` (loose or packed)."""
    return [(a, s) for a in config.algos for s in config.run_seeds()
            if load_curve(out, a, s, "running it again") is None]


# ------------------------------------------------------------------------ packed curves
PACK = "curves.jsonl.xz"
_PACKS: dict[Path, tuple[tuple[int, int], dict[tuple[str, int], dict[str, Any]]]] = {}


def packed_curves(out: Path) -> dict[tuple[str, int], dict[str, Any]]:
    """The curves packed in `out` by (algo, seed) ({} without a pack); read once per change.

    A pack that cannot be read is an ExperimentError, never an empty study: `--resume` would
    otherwise run everything again and `cra pack` overwrite the only copy.
    """
    path = Path(out) / PACK
    try:
        st = path.stat()
    except FileNotFoundError:
        return {}
    key = (st.st_mtime_ns, st.st_size)
    cached = _PACKS.get(path)
    if cached is not None and cached[0] == key:
        return cached[1]
    curves: dict[tuple[str, int], dict[str, Any]] = {}
    try:
        with lzma.open(path, "rt", encoding="utf-8") as f:
            for n, line in enumerate(f, 1):
                data = json.loads(line)
                problem = curve_problem(data)
                if problem is not None:
                    raise ValueError(f"line {n}: {problem}")
                curves[(str(data["algo"]), int(data["seed"]))] = data
    except (OSError, EOFError, lzma.LZMAError, ValueError, RecursionError) as err:
        raise ExperimentError(f"{path} cannot be read ({err}); move it away to run the study "
                              f"again, or restore it") from None
    _PACKS[path] = (key, curves)
    return curves


def load_curve(out: Path, algo: str, seed: int,
               unusable: str = SKIPPED) -> dict[str, Any] | None:
    """Run (algo, seed)'s complete curve: the loose file if complete, else the packed one."""
    loose = read_curve(curve_path(out, algo, seed), unusable)
    return loose if loose is not None else packed_curves(out).get((algo, seed))


def study_curves(out: Path) -> dict[tuple[str, int], dict[str, Any]]:
    """Every complete curve in `out`, packed and loose (a loose file replaces its packed one)."""
    out = Path(out)
    curves = dict(packed_curves(out))
    for path in sorted(out.glob("*/seed_*.json")):
        c = read_curve(path, "left out")
        if c is not None and path == curve_path(out, str(c["algo"]), int(c["seed"])):
            curves[(str(c["algo"]), int(c["seed"]))] = c
    return curves


def algo_curves(out: Path, algo: str) -> list[dict[str, Any]]:
    """`algo`'s complete curves in `out`, loose or packed, in file-name order (seed_0, seed_1,
    seed_10, ...: the order of `sorted(glob("seed_*.json"))`, which tables were made with)."""
    found = [(f"seed_{seed}.json", c) for (a, seed), c in study_curves(out).items() if a == algo]
    return [c for _, c in sorted(found, key=lambda x: x[0])]


def pack_study(out: Path) -> tuple[int, int]:
    """Fold the loose curve files of `out` into its pack: (curves packed, files removed).

    The new pack is written beside the old, read back and compared before it replaces it;
    only then are the loose files it holds removed, so a failure at any point loses nothing.
    Incomplete or misplaced files are left where they are.
    """
    out = Path(out)
    curves = study_curves(out)
    loose = [p for p in sorted(out.glob("*/seed_*.json"))
             if (c := read_curve(p, "left as it is")) is not None
             and curves.get((str(c["algo"]), int(c["seed"]))) == c]
    if not curves:
        return 0, 0
    order = sorted(curves, key=lambda k: (k[0], k[1]))
    fd, tmp = tempfile.mkstemp(dir=out, prefix=f".{PACK}.", suffix=".tmp")
    os.close(fd)
    try:
        with lzma.open(tmp, "wt", encoding="utf-8", preset=9) as f:
            for k in order:
                f.write(json.dumps(curves[k], allow_nan=True) + "\n")
        with lzma.open(tmp, "rt", encoding="utf-8") as f:
            back = [json.loads(line) for line in f]
        if back != [curves[k] for k in order]:
            raise ExperimentError(f"{out}: the new pack did not read back equal; nothing changed")
        os.replace(tmp, out / PACK)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    for p in loose:
        p.unlink()
    return len(curves), len(loose)


def unpack_study(out: Path) -> int:
    """Write every packed curve of `out` back as its loose file (an existing one is kept), then
    remove the pack: the number of files written."""
    out = Path(out)
    written = 0
    for (algo, seed), c in packed_curves(out).items():
        path = curve_path(out, algo, seed)
        if not path.exists() or read_curve(path, "replaced by its packed curve") is None:
            atomic_write_json(path, c)
            written += 1
    (out / PACK).unlink(missing_ok=True)
    return written
