"""The baselines' learning curves: success on the fixed validation poses against the physics
steps simulated, every method that trains on one Table I row per panel, one line per seed."""

from __future__ import annotations

import matplotlib.pyplot as plt
import pandas as pd
from matplotlib.ticker import NullFormatter

from mcexp.core.paper import TABLE1_ROWS

__all__ = ["COLOURS", "validation_curves"]

COLOURS = {
    "robust, PI-BB": "#1b9e77",
    "robust, CMA-ES": "#d95f02",
    "robust_dr, PI-BB": "#66a61e",
    "base, PI-BB": "0.55",
    "ppo ×1": "#7570b3",
    "ppo ×10": "#e7298a",
}
"""A colour per curve (``validation.csv``'s ``curve``); others take matplotlib's cycle."""


def validation_curves(curves: pd.DataFrame):
    """One panel per Table I row in ``curves`` (``mcexp validation``'s ``validation.csv``:
    ``task``, ``chamfer_ratio``, ``curve``, ``seed``, ``physics_steps``,
    ``validation_success``), the success fraction on the validation poses against the
    physics steps simulated (log scale: a point at zero steps, the untrained start, is left
    out), one line per job, a colour per method."""
    rows = [
        (t, r)
        for t, r in TABLE1_ROWS
        if ((curves["task"] == t) & ((curves["chamfer_ratio"] - r).abs() < 1e-9)).any()
    ]
    cols = min(3, max(1, len(rows)))
    nrows = max(1, -(-len(rows) // cols))
    fig, axes = plt.subplots(
        nrows, cols, figsize=(3.4 * cols + 0.6, 3.0 * nrows + 0.4), squeeze=False, sharey=True
    )
    flat = list(axes.flat)
    for ax in flat[len(rows) :]:
        ax.set_visible(False)
    extra = iter(f"C{i}" for i in range(len(curves["curve"].unique()) + 10))
    colours = dict(COLOURS)
    for ax, (task, ratio) in zip(flat, rows, strict=False):
        here = curves[(curves["task"] == task) & ((curves["chamfer_ratio"] - ratio).abs() < 1e-9)]
        for (name, _), c in here.groupby(["curve", "job"], sort=True):
            if name not in colours:
                colours[name] = next(extra)
            colour = colours[name]
            c = c[c["physics_steps"] > 0].sort_values("physics_steps")
            ax.plot(
                c["physics_steps"],
                c["validation_success"],
                color=colour,
                lw=1.2,
                alpha=0.85,
                marker=".",
                ms=3,
                drawstyle="steps-post",
            )
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())
        ax.set_ylim(-0.03, 1.03)
        ax.set_xlabel("physics steps simulated")
        ax.set_title(f"{task}, chamfer ratio {ratio:g}", fontsize=9)
    for ax in axes[:, 0]:
        ax.set_ylabel("success on the validation poses")
    if not rows:
        flat[0].set_visible(True)
        flat[0].text(0.5, 0.5, "no learning curve", ha="center", transform=flat[0].transAxes)
    shown = [name for name in colours if (curves.get("curve", pd.Series()) == name).any()]
    handles = [plt.Line2D([], [], color=colours[name], lw=1.5) for name in shown]
    fig.legend(
        handles,
        [f"{name} (one line per seed)" for name in shown],
        loc="upper center",
        bbox_to_anchor=(0.5, 0.0),
        ncol=min(3, max(1, len(shown))),
        fontsize=7,
    )
    fig.tight_layout()
    return fig
