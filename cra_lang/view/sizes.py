"""The sizes `cra analyze` reports, per horizon, and their small log-scale plot (SVG).

For every horizon h up to H: the CRA's states (they do not grow), the configurations reachable
within h (the emulating RM's states, Theorem 5: what `cra analyze --horizon h` reports as
`reachable_configurations`) and the closed form |U ∪ F|(Γ + 1)^k of Theorem 6.  One
breadth-first search to H gives every h at once: a configuration is reachable within h exactly
when its breadth-first depth is at most h.  The search is bounded like `cra analyze`'s
(`--max-states`); past the bound the plot says how far it got.  Drawn here as SVG, not with
matplotlib, so `cra view` stays light.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from html import escape

import numpy as np

from cra_lang.analysis.emulating_rm import states_formula
from cra_lang.analysis.summary import layer_budget
from cra_lang.machine.configurations import reachable, reachable_bound
from cra_lang.machine.machine import Machine

SAMPLES = 120  # horizons plotted at most
W, H_PX = 560.0, 290.0
PAD_L, PAD_R, PAD_T, PAD_B = 58.0, 16.0, 54.0, 40.0  # the legend sits above the frame


@dataclass(frozen=True)
class Sizes:
    horizon: int
    states: int  # |U ∪ F| of the CRA
    horizons: tuple[int, ...]
    reachable: tuple[int | None, ...]  # None past `searched`
    closed_form: tuple[int, ...]
    searched: int  # horizons up to this one have exact reachable counts
    note: str | None  # why the search stopped early

    def to_json(self) -> dict[str, object]:
        return {"horizon": self.horizon, "states": self.states, "horizons": list(self.horizons),
                "reachable_configurations": list(self.reachable),
                "states_formula": [str(v) for v in self.closed_form],
                "searched": self.searched, "note": self.note}


def sample_horizons(horizon: int) -> list[int]:
    """Every horizon up to SAMPLES, else SAMPLES of them evenly spread, H included."""
    if horizon <= SAMPLES:
        return list(range(1, horizon + 1))
    return sorted({max(1, round(horizon * i / SAMPLES)) for i in range(1, SAMPLES + 1)})


def sizes(m: Machine, horizon: int, max_states: int) -> Sizes:
    """The per-horizon sizes of `m` up to `horizon` (ValueError if the horizon is not positive
    or its Γ overflows 64-bit counters)."""
    hs = sample_horizons(horizon)
    closed = tuple(states_formula(m, h) for h in hs)  # raises for a bad horizon
    bound = reachable_bound(m, horizon)
    layers = None if bound <= max_states else layer_budget(max_states)
    reach = reachable(m, horizon, max_configs=max_states, max_layers=layers)
    depth = np.asarray(reach.depth)
    searched = horizon if reach.complete else int(depth.max())
    cum = np.cumsum(np.bincount(depth, minlength=searched + 1))
    counts = tuple(int(cum[min(h, len(cum) - 1)]) if h <= searched else None for h in hs)
    note = None
    if not reach.complete:
        note = (f"the search stopped at depth {searched:,} of {horizon:,} with {len(reach):,} "
                f"configurations (the --max-states bound {max_states:,})")
    return Sizes(horizon, m.num_states, tuple(hs), counts, closed, searched, note)


# ------------------------------------------------------------------------ plot
def _log(v: int) -> float:
    return math.log10(v) if v > 0 else 0.0


def _f(x: float) -> str:
    return f"{x:.1f}".rstrip("0").rstrip(".")


def _nice_step(span: float) -> int:
    raw = span / 5
    mag = 10 ** math.floor(math.log10(raw)) if raw > 0 else 1
    for k in (1, 2, 5, 10):
        if k * mag >= raw:
            return max(1, int(k * mag))
    return max(1, int(10 * mag))


def plot_svg(s: Sizes) -> str:
    """A small log-scale plot of the three series against the horizon."""
    values = [s.states, *s.closed_form, *(v for v in s.reachable if v is not None)]
    lo = math.floor(min(_log(v) for v in values))
    hi = max(math.ceil(max(_log(v) for v in values)), lo + 1)
    x0, x1 = PAD_L, W - PAD_R
    y0, y1 = H_PX - PAD_B, PAD_T
    hmax = max(s.horizons[-1], 2)

    def px(h: float) -> float:
        return x0 + (x1 - x0) * (h - 1) / (hmax - 1)

    def py(v: int) -> float:
        return y0 + (y1 - y0) * (_log(v) - lo) / (hi - lo)

    out = [f'<svg xmlns="http://www.w3.org/2000/svg" class="cra-sizes-plot" viewBox="0 0 '
           f'{_f(W)} {_f(H_PX)}" width="{_f(W)}" height="{_f(H_PX)}" font-size="11" '
           f'font-family="sans-serif" role="img">',
           "<title>states of the CRA and of its emulating reward machine per horizon</title>",
           f'<rect x="{_f(x0)}" y="{_f(y1)}" width="{_f(x1 - x0)}" height="{_f(y0 - y1)}" '
           f'fill="#fbfbfc" stroke="#ced4da"/>']
    step = max(1, math.ceil((hi - lo) / 6))
    for k in range(lo, hi + 1, step):
        y = py(10**k)
        out.append(f'<line x1="{_f(x0)}" x2="{_f(x1)}" y1="{_f(y)}" y2="{_f(y)}" '
                   f'stroke="#e9ecef"/><text x="{_f(x0 - 6)}" y="{_f(y + 4)}" '
                   f'text-anchor="end">10<tspan dy="-5" font-size="8">{k}</tspan></text>')
    xstep = _nice_step(hmax)
    for h in range(xstep, hmax + 1, xstep):
        x = px(h)
        out.append(f'<line x1="{_f(x)}" x2="{_f(x)}" y1="{_f(y0)}" y2="{_f(y0 + 4)}" '
                   f'stroke="#868e96"/><text x="{_f(x)}" y="{_f(y0 + 15)}" '
                   f'text-anchor="middle">{h:,}</text>')
    out.append(f'<text x="{_f((x0 + x1) / 2)}" y="{_f(H_PX - 6)}" text-anchor="middle">'
               f"horizon H</text>")
    series = [
        ("closed form |U∪F|(Γ+1)^k", "#e8590c", "6 4",
         list(zip(s.horizons, s.closed_form, strict=True))),
        ("reachable configurations = emulating RM states", "#1971c2", "",
         [(h, v) for h, v in zip(s.horizons, s.reachable, strict=True) if v is not None]),
        ("CRA states", "#495057", "2 3", [(h, s.states) for h in s.horizons]),
    ]
    for k, (name, color, dash, pts) in enumerate(series):
        if not pts:
            continue
        d = " ".join(f"{_f(px(h))},{_f(py(v))}" for h, v in pts)
        dash_attr = f' stroke-dasharray="{dash}"' if dash else ""
        out.append(f'<polyline class="cra-series-{k}" points="{d}" fill="none" '
                   f'stroke="{color}" stroke-width="2"{dash_attr}/>')
        ly = 14 + 14 * k
        out.append(f'<line x1="{_f(x0 + 10)}" x2="{_f(x0 + 34)}" y1="{_f(ly - 4)}" '
                   f'y2="{_f(ly - 4)}" stroke="{color}" stroke-width="2"{dash_attr}/>'
                   f'<text x="{_f(x0 + 40)}" y="{_f(ly)}">{escape(name)}</text>')
    for h, v in zip(s.horizons, s.reachable, strict=True):  # hover: exact numbers
        if v is not None:
            out.append(f'<circle cx="{_f(px(h))}" cy="{_f(py(v))}" r="3" fill="#1971c2" '
                       f'fill-opacity="0"><title>H = {h:,}: {v:,} reachable configurations'
                       f"</title></circle>")
    out.append("</svg>")
    return "\n".join(out)


def _int(v: int | None) -> str:
    """Thousands separators, or m.mmme+N past 10^15 (from log10: exact ints of any size)."""
    if v is None:
        return "–"
    if v < 10**15:
        return f"{v:,}"
    lg = math.log10(v)
    e = math.floor(lg)
    return f"{10 ** (lg - e):.3f}e+{e}"


def table_html(s: Sizes) -> str:
    """The numbers at a few horizons (H among them), as `cra analyze` would print them."""
    picks = sorted({s.horizons[round(i * (len(s.horizons) - 1) / 4)] for i in range(5)})
    rows = []
    for h in picks:
        i = s.horizons.index(h)
        rows.append(f"<tr><td>{h:,}</td><td>{s.states:,}</td><td>{_int(s.reachable[i])}</td>"
                    f"<td>{_int(s.closed_form[i])}</td></tr>")
    return ('<table class="cra-sizes-table"><thead><tr><th>H</th><th>CRA states</th>'
            "<th>reachable configurations<br>(emulating RM states)</th>"
            "<th>closed form<br>|U∪F|(Γ+1)<sup>k</sup></th></tr></thead><tbody>"
            + "".join(rows) + "</tbody></table>")
