"""Learning-curve figures: mean over seeds with a bootstrap 95% band, one line per algorithm."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from cra_lang.experiments.config import env_name


class PlotError(ValueError):
    pass


def load_curves(out: Path) -> tuple[dict, dict[str, list[dict]]]:
    """(config, {algo: [curve, ...]}) of a `cra train` directory."""
    from cra_lang.experiments.config import ExperimentConfig
    from cra_lang.experiments.results import load_curve

    cfg_path = out / "config.json"
    if not cfg_path.is_file():
        raise PlotError(f"{out} is not a `cra train` directory (no config.json)")
    try:
        config = ExperimentConfig.from_dict(json.loads(cfg_path.read_text(encoding="utf-8")))
    except (ValueError, TypeError, KeyError) as err:
        raise PlotError(f"{cfg_path} is not a cra train config ({err})") from None
    curves = {}
    for algo in config.algos:
        found = [c for s in config.run_seeds()
                 if (c := load_curve(out, algo, s)) is not None]
        if found:
            curves[algo] = found
    if not curves:
        raise PlotError(f"{out} has no finished runs yet")
    return config.to_dict(), curves


CONFIDENCE = 0.95
BAND_TEXT = f"mean over seeds; bands: {CONFIDENCE:.0%} bootstrap CI of the mean"


def plot_experiment(out: Path, dest: Path, metric: str = "success",
                    title: str | None = None) -> int:
    """Write the figure of a `cra train` directory to `dest`; the number of algorithms."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    config, curves = load_curves(out)
    fig = curve_figure(config, curves, metric, title)
    dest.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(dest)
    plt.close(fig)
    return len(curves)


def curve_figure(config: dict, curves: dict[str, list[dict]], metric: str = "success",
                 title: str | None = None):
    """One line per algorithm (mean over seeds) with its 95% bootstrap CI band, labelled."""
    import matplotlib.pyplot as plt

    from cra_lang.experiments.stats import bootstrap_band

    fig, ax = plt.subplots(figsize=(7, 4.2))
    for algo, runs in curves.items():
        n = min(len(r["steps"]) for r in runs)
        x = np.asarray(runs[0]["steps"][:n])
        y = np.array([[np.nan if v is None else v for v in r[metric][:n]] for r in runs],
                     dtype=np.float64)
        y = np.nan_to_num(y, nan=0.0)
        mean, lo, hi = bootstrap_band(y, n_resamples=2_000, confidence=CONFIDENCE)
        (line,) = ax.plot(x, mean, label=f"{algo.upper()} ({len(runs)} seeds)")
        ax.fill_between(x, lo, hi, color=line.get_color(), alpha=0.2, linewidth=0)
    ax.set_xlabel("environment steps")
    ax.set_ylabel({"success": "greedy success rate"}.get(metric, metric))
    where = config.get("env_name") or env_name(config["env_id"], config.get("env_kwargs", {}))
    ax.set_title(title or f"{Path(config['spec_path']).stem} in {where} "
                          f"({config['preset']})")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, title=BAND_TEXT, title_fontsize=7)
    fig.tight_layout()
    return fig
