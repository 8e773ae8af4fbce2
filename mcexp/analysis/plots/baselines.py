"""The baselines' learning curves: success on the fixed validation poses against the physics
steps simulated, every method that trains on one Table I row per panel, one line per seed."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.ticker import NullFormatter

from mcexp.core.paper import TABLE1_ROWS

__all__ = ["COLOURS", "early_warning", "exploration_figure", "validation_curves"]

COLOURS = {
    "robust, PI-BB": "#1b9e77",
    "robust, CMA-ES": "#d95f02",
    "robust_dr, PI-BB": "#66a61e",
    "base, PI-BB": "0.55",
    "ppo ×1": "#7570b3",
    "ppo ×1 (10 Hz)": "0.1",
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


def early_warning(sep: pd.DataFrame, level: float = 0.9):
    """How early the pads tell a failing trial from a succeeding one: per task a panel, the
    AUC of :func:`mcexp.analysis.feedback.separation` over the trial's time, a line per
    (chamfer ratio, method); the dotted line is ``level``."""
    tasks = [t for t in ("pih", "mmpih") if (sep.get("task", pd.Series()) == t).any()]
    fig, axes = plt.subplots(
        1, max(1, len(tasks)), figsize=(4.6 * max(1, len(tasks)), 3.3), squeeze=False
    )
    styles = {"base": "-", "robust": "--", "robust_dr": ":"}
    for ax, task in zip(axes[0], tasks, strict=False):
        here = sep[sep["task"] == task]
        ratios = sorted(here["chamfer_ratio"].unique())
        shades = dict(zip(ratios, plt.cm.viridis([0.1, 0.5, 0.85][: len(ratios)]), strict=True))
        for (ratio, method), g in here.groupby(["chamfer_ratio", "method"], sort=True):
            ax.plot(
                g["time_s"],
                g["auc"],
                color=shades[ratio],
                ls=styles.get(method, "-."),
                lw=1.3,
                label=f"{method}, chamfer {ratio:g} ({g['failures'].iloc[0]} of "
                f"{g['trials'].iloc[0]} fail)",
            )
        ax.axhline(level, color="0.4", ls=":", lw=1)
        ax.set_ylim(0.3, 1.02)
        ax.set_xlabel("time into the trial (s)")
        ax.set_title(f"{task}: failing vs succeeding trials, same policy", fontsize=9)
        ax.legend(fontsize=6.5, loc="lower right")
    axes[0][0].set_ylabel("AUC: failing pads descended less")
    if not tasks:
        axes[0][0].text(
            0.5, 0.5, "no row with both outcomes", ha="center", transform=axes[0][0].transAxes
        )
    fig.tight_layout()
    return fig


def exploration_figure(table: pd.DataFrame):
    """One panel per task in ``table`` (``mcexp exploration``'s ``episodes.csv``): per PPO job
    (chamfer ratio, budget, seed) its episodes' cost J on a log scale, acting with its mean
    action (grey) and with its own exploration noise (its method's colour), each a box whose
    whiskers reach the smallest and the largest episode; a dotted line over each job marks
    its terminal term's bound (``terminal_bound``), where it saturates."""
    tasks = [t for t in ("pih", "mmpih") if (table.get("task", pd.Series()) == t).any()]
    jobs = table.drop_duplicates("job")
    widest = max([int((jobs["task"] == t).sum()) for t in tasks] or [1])
    fig, axes = plt.subplots(
        max(1, len(tasks)),
        1,
        figsize=(max(5.0, 0.62 * widest + 1.5), 3.1 * max(1, len(tasks))),
        squeeze=False,
    )
    for ax, task in zip(axes[:, 0], tasks, strict=False):
        here = jobs[jobs["task"] == task].sort_values(["chamfer_ratio", "method", "seed"])
        labels = []
        for i, job in enumerate(here.itertuples()):
            for shift, mode in ((-0.2, "mean"), (0.2, "exploring")):
                cost = table[(table["job"] == job.job) & (table["mode"] == mode)]["cost"]
                colour = "0.6" if mode == "mean" else COLOURS.get(job.method, "C3")
                ax.boxplot(
                    cost.to_numpy(float),
                    positions=[i + shift],
                    widths=0.32,
                    whis=(0, 100),
                    patch_artist=True,
                    boxprops={"facecolor": colour, "edgecolor": "0.2", "lw": 0.7},
                    medianprops={"color": "k", "lw": 1},
                    whiskerprops={"lw": 0.7},
                    capprops={"lw": 0.7},
                    showfliers=False,
                )
            labels.append(f"{job.chamfer_ratio:g}\n{job.method}\nseed {job.seed}")
        for i, job in enumerate(here.itertuples()):
            bound = float(table.loc[table["job"] == job.job, "terminal_bound"].iloc[0])
            if np.isfinite(bound):  # the job's own: C grows with the chamfer
                ax.hlines(bound, i - 0.45, i + 0.45, color="0.25", ls=":", lw=1.1)
        ax.set_xticks(range(len(labels)), labels, fontsize=6.5)
        ax.set_xlim(-0.6, len(labels) - 0.4)
        ax.set_yscale("log")
        ax.set_ylabel("episode cost J")
        ax.set_title(
            f"{task}: PPO on its validation poses, mean action (grey) and exploring;"
            " dotted: the terminal term's bound",
            fontsize=9,
        )
    if not tasks:
        axes[0, 0].text(0.5, 0.5, "no ppo job", ha="center", transform=axes[0, 0].transAxes)
    fig.tight_layout()
    return fig
