"""A complexity report over a sweep of horizons, like Figures 4.6-4.7 of Bester 2024.

For each horizon: the CRA's and the emulating RM's states, transitions and cyclomatic
complexity (radon, of the emitted Python), materialised where the state budget allows and the
closed forms of Theorems 6-7 always.  Writes report.md, report.json and PNG+SVG plots (log
scale).  matplotlib is imported only to plot.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cra_lang.analysis.emulating_rm import DEFAULT_MAX_STATES
from cra_lang.analysis.summary import analyze
from cra_lang.machine.machine import Machine


def parse_horizons(text: str) -> list[int]:
    """'10:200:10' (start:stop:step, stop included) or '10,50,100'."""
    try:
        if ":" in text:
            parts = [int(x) for x in text.split(":")]
            if len(parts) not in (2, 3):
                raise ValueError
            start, stop = parts[0], parts[1]
            step = parts[2] if len(parts) == 3 else 1
            if step <= 0:
                raise ValueError
            hs = list(range(start, stop + 1, step))
        else:
            hs = [int(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise ValueError(f"--horizons {text!r}: use START:STOP:STEP or a comma list") from None
    if not hs or min(hs) <= 0:
        raise ValueError(f"--horizons {text!r}: horizons must be positive")
    return hs


def sweep(m: Machine, horizons: list[int], max_states: int = DEFAULT_MAX_STATES,
          code: bool = True, on_row: Callable[[int, int, int], None] | None = None
          ) -> list[dict[str, Any]]:
    """One `analyze` row per horizon; `on_row(i, n, h)` is called before the i-th of n."""
    rows = []
    for i, h in enumerate(horizons, 1):
        if on_row is not None:
            on_row(i, len(horizons), h)
        rows.append(analyze(m, h, max_states, code=code)[0])
    return rows


def _md_int(n: int | None) -> str:
    if n is None:
        return "–"
    return f"{n:,}" if n < 10**15 else f"{n:.3e}"


def write_report(m: Machine, rows: list[dict[str, Any]], out: Path, command: str) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    files = [out / "report.json", out / "report.md"]
    files[0].write_text(json.dumps({"spec": m.name, "command": command, "rows": rows},
                                   indent=2) + "\n", encoding="utf-8")
    lines = [
        f"# Complexity of `{m.name}` and its emulating reward machine",
        "",
        f"Made with `{command}`.",
        "",
        "Figures 4.6-4.7 of Bester 2024: the CRA does not grow with the horizon H; its "
        "emulating RM (Theorem 5) does.  *Materialised* counts are over the configurations "
        "reachable within H; *closed form* is the thesis's |U∪F|(Γ+1)^k states and "
        "|U|(Γ+1)^k|Σ| transitions.  Cyclomatic complexity is radon's, of the Python module "
        "`cra compile --emit python` writes for each automaton (– where too large to emit).",
        "",
        "| H | Γ | CRA states | CRA transitions | CRA cyclomatic | RM states | RM transitions "
        "| RM rules | RM cyclomatic | RM states (closed form) | RM transitions (closed form) |",
        "|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        c, e = r["cra"], r["emulating_rm"]
        lines.append(
            f"| {r['horizon']} | {r['gamma_bound']:,} | {c['states']} | {c['transitions']} | "
            f"{_md_int(c['cyclomatic'])} | {_md_int(e['states'])} | {_md_int(e['transitions'])} "
            f"| {_md_int(e['rules'])} | {_md_int(e['cyclomatic'])} | "
            f"{_md_int(e['states_formula'])} | {_md_int(e['transitions_formula'])} |")
    lines += ["", "Plots: " + ", ".join(f"[{n}]({n}.png) ([svg]({n}.svg))"
                                        for n in ("states", "transitions", "cyclomatic")), ""]
    files[1].write_text("\n".join(lines) + "\n", encoding="utf-8")
    files += _plots(m, rows, out)
    return files


def _plots(m: Machine, rows: list[dict[str, Any]], out: Path) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    hs = [r["horizon"] for r in rows]
    series = {
        "states": ("states", "states_formula"),
        "transitions": ("transitions", "transitions_formula"),
        "cyclomatic": ("cyclomatic", None),
    }
    files = []
    for name, (key, formula) in series.items():
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot(hs, [r["cra"][key] for r in rows], "o-", label="CRA")
        rm = [(h, r["emulating_rm"][key]) for h, r in zip(hs, rows, strict=True)
              if r["emulating_rm"][key] is not None]
        if rm:
            ax.plot(*zip(*rm, strict=True), "s-", label="emulating RM (materialised)")
        if formula:
            ax.plot(hs, [float(r["emulating_rm"][formula]) for r in rows], "--",
                    label="emulating RM (closed form)")
        ax.set_yscale("log")
        ax.set_xlabel("horizon H (upper bound on task-string length)")
        ax.set_ylabel(name if name != "cyclomatic" else "cyclomatic complexity (radon)")
        ax.set_title(f"{m.name}: {name}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend()
        fig.tight_layout()
        for ext in ("png", "svg"):
            path = out / f"{name}.{ext}"
            fig.savefig(path, dpi=120 if ext == "png" else None,
                        metadata={"Date": None} if ext == "svg" else None)
            files.append(path)
        plt.close(fig)
    return files
