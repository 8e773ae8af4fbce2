"""Learning curves: a job's cost components per update, and robust trainings' cost over the
rollouts they simulated (the convergence study's tables).
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.ticker import FuncFormatter, NullFormatter

from mcexp.core.costs import COMPONENTS

__all__ = ["learning_curve", "rollout_curves"]


def learning_curve(curve: pd.DataFrame, title: str = "", flat: bool = False):
    """Each weighted component of J (Eq. J_i) of the mean policy per update, and the best
    policy so far (``best_total``, dashed); ``flat``: the job's curve is flat (its best policy
    improved on the start by < 5 %), said in the title."""
    fig, ax = plt.subplots(figsize=(6, 3.6))
    for name in COMPONENTS:
        col = f"mean_{name}"
        if col in curve and np.any(curve[col] != 0):
            ax.plot(
                curve["update"],
                curve[col],
                lw=2 if name == "total" else 1.2,
                label="total (mean policy)" if name == "total" else name,
                color="k" if name == "total" else f"C{COMPONENTS.index(name) - 1}",
            )
    if "best_total" in curve:
        ax.plot(
            curve["update"],
            curve["best_total"],
            lw=2,
            ls="--",
            color="#7570b3",
            label="total (best so far)",
        )
    ax.set_yscale("symlog", linthresh=1e-2)
    # plain numbers (0.01, 1, 100): the default 10^k labels are typeset with mathtext, which
    # took a quarter of the report's time over its per-job curves
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.set_xlabel("update")
    ax.set_ylabel("cost, αᵢ × term (dimensionless)")
    title = f"Learning curve: {title}" if title else "Learning curve"
    if flat:
        ax.set_title(f"FLAT (improved by < 5 %). {title}", fontsize=9, color="#b2182b")
    else:
        ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.18))
    return fig


def rollout_curves(curves: pd.DataFrame, jobs: pd.DataFrame, within: float = 0.05):
    """Robust trainings' incumbent cost against the rollouts they simulated, one panel per
    task, one colour per chamfer ratio, PI-BB solid and CMA-ES dashed (every seed a line);
    a dot where each curve comes within ``within`` of its final cost and stays.

    ``curves``: rows of ``update``, ``rollouts``, ``best_total`` and ``job``; ``jobs``: one row
    per job with ``task``, ``method``, ``optimizer``, ``chamfer_ratio`` and ``best_settles_at``
    (a convergence study's tables)."""
    jobs = jobs.drop_duplicates("job").set_index("job")
    robust = jobs[jobs["method"] == "robust"]
    tasks = sorted(robust["task"].unique(), key=["pih", "mmpih"].index)
    fig, axes = plt.subplots(1, len(tasks), figsize=(5 * len(tasks), 3.6), squeeze=False)
    ratios = sorted(robust["chamfer_ratio"].unique())
    colours = dict(zip(ratios, plt.cm.viridis(np.linspace(0.1, 0.85, len(ratios))), strict=True))
    styles = {"pibb": "-", "cmaes": "--"}
    for ax, task in zip(axes[0], tasks, strict=True):
        shown = set()
        for name, job in robust[robust["task"] == task].iterrows():
            c = curves[curves["job"] == name]
            key = (job["optimizer"], job["chamfer_ratio"])
            label = None if key in shown else f"{job['optimizer']}, chamfer {key[1]:g}"
            shown.add(key)
            style = dict(color=colours[key[1]], ls=styles.get(key[0], ":"), lw=1.2)
            ax.plot(c["rollouts"] / 1e3, c["best_total"], label=label, **style)
            settled = c[c["update"] == job["best_settles_at"]]
            dot = settled["rollouts"] / 1e3, settled["best_total"]
            ax.plot(*dot, "o", ms=4, color=style["color"])
        ax.set_yscale("log")
        plain = FuncFormatter(lambda v, _: f"{v:g}")
        ax.yaxis.set_major_formatter(plain)
        low, high = ax.get_ylim()
        ax.yaxis.set_minor_formatter(plain if high < 10 * low else NullFormatter())
        ax.set_xlabel("rollouts simulated (thousands)")
        ax.set_ylabel("cost J of the best policy so far")
        ax.set_title(
            f"{task}: robust training, cost over rollouts (dot: within {within:.0%} of final)",
            fontsize=9,
        )
        ax.legend(fontsize=7)
    fig.tight_layout()
    return fig
