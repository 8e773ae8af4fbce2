"""Success of the held-out trials: each trial over the hole's pose error, success over a
regular grid of that error, and Table I's successes per training seed beside the paper's.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

__all__ = ["success_map", "success_scatter", "table1_seeds"]


_COLORS = {"base": "#d95f02", "robust": "#1b9e77", "robust_dr": "#7570b3"}


def _with_paper(label: str, ok: int, n: int, paper: dict[str, int] | None) -> str:
    """A panel's title: the policy, its successes, and the paper's count where it has one."""
    text = f"{label}: {ok}/{n}"
    if paper and label in paper:
        text += f" (paper {paper[label]}/20)"
    return text


def success_scatter(
    trials: dict[str, pd.DataFrame], what: str = "", paper: dict[str, int] | None = None
):
    """Each test trial as a point in (δx, δθ), filled where it succeeded (the paper's
    Fig. SandF); one panel per policy; ``what``: the task and row, in the title; ``paper``:
    label → the paper's successes of 20 for that policy's row, beside ours."""
    fig, axes = plt.subplots(
        1, len(trials), figsize=(3.4 * len(trials), 3.2), sharey=True, layout="constrained"
    )
    axes = np.atleast_1d(axes)
    for ax, (label, df) in zip(axes, trials.items(), strict=True):
        ok = df["success"].astype(bool)
        ax.scatter(df.loc[ok, "dx_mm"], df.loc[ok, "dtheta_deg"], c="#1b9e77", label="success")
        ax.scatter(
            df.loc[~ok, "dx_mm"],
            df.loc[~ok, "dtheta_deg"],
            marker="x",
            c="#d95f02",
            label="failure",
        )
        ax.set_title(_with_paper(label, int(ok.sum()), len(df), paper), fontsize=9)
        ax.set_xlabel(r"bore entrance's offset $\delta x$ (mm)")
    axes[0].set_ylabel(r"hole's rotation $\delta\theta$ (deg)")
    axes[0].legend(fontsize=8)
    title = "Held-out test trials: the hole's pose error, success or failure"
    fig.suptitle(f"{title}\n{what}" if what else title, fontsize=9)
    return fig


def success_map(grids: dict[str, pd.DataFrame], title: str = ""):
    """Success over a regular grid of hole offsets, one panel per policy (the feasible
    region); ``grids``: label → DataFrame with dx_mm, dtheta_deg, success; ``title``: the
    task and row, after what the figure shows."""
    fig, axes = plt.subplots(
        1, len(grids), figsize=(3.4 * len(grids), 3.2), sharey=True, layout="constrained"
    )
    axes = np.atleast_1d(axes)
    for ax, (label, df) in zip(axes, grids.items(), strict=True):
        table = df.pivot_table(
            index="dtheta_deg", columns="dx_mm", values="success", aggfunc="mean"
        )
        ax.pcolormesh(
            table.columns,
            table.index,
            table.to_numpy(dtype=float),
            cmap="RdYlGn",
            vmin=0,
            vmax=1,
            shading="nearest",
        )
        ax.set_title(f"{label}: {int(df['success'].sum())}/{len(df)}", fontsize=9)
        ax.set_xlabel(r"bore entrance's offset $\delta x$ (mm)")
        ax.grid(False)
    axes[0].set_ylabel(r"hole's rotation $\delta\theta$ (deg)")
    what = "Success over a regular grid of the hole's pose error (green: success, red: failure)"
    fig.suptitle(f"{what}\n{title}" if title else what, fontsize=9)
    return fig


def _spread_ties(values: np.ndarray, step: float) -> np.ndarray:
    """Horizontal offsets that put equal values side by side, centred."""
    out = np.zeros(len(values))
    for v in np.unique(values):
        idx = np.flatnonzero(values == v)
        out[idx] = (np.arange(idx.size) - (idx.size - 1) / 2) * step
    return out


def table1_seeds(table: pd.DataFrame, title: str = ""):
    """Table I over training seeds, one group per row of ``table`` (:func:`mcexp.analysis.report.
    table1`): each seed's successes (points, ties side by side), the pooled count per seed with its
    Wilson 95 % interval (bar), the paper's count (star), base and robust side by side, and
    McNemar's p of robust against base above each group."""
    n_rows = len(table)
    fig, ax = plt.subplots(figsize=(max(6.0, 1.7 * n_rows + 1.5), 4.2))
    top = 20
    for i, (_, row) in enumerate(table.iterrows()):
        for side, method in ((-1, "base"), (1, "robust")):
            color = _COLORS[method]
            x = i + 0.24 * side
            counts = np.asarray(row[f"{method}_counts"], dtype=float)
            seeds = max(int(row[f"{method}_n_seeds"]), 1)
            per = row[f"{method}_n"] / seeds if row[f"{method}_n"] else 20
            top = max(top, per)
            ax.scatter(
                x + _spread_ties(counts, 0.045),
                counts,
                s=22,
                color=color,
                alpha=0.75,
                edgecolor="none",
                label=f"{method}: one training seed" if i == 0 else None,
                zorder=3,
            )
            if row[f"{method}_n"]:
                rate, lo, hi = row[f"{method}_rate"], row[f"{method}_lo"], row[f"{method}_hi"]
                ax.errorbar(
                    x + 0.12 * side,
                    rate * per,
                    yerr=[[(rate - lo) * per], [(hi - rate) * per]],
                    fmt="s",
                    ms=5,
                    color=color,
                    capsize=3,
                    label=f"{method}: pooled, Wilson 95 %" if i == 0 else None,
                    zorder=4,
                )
            paper = row.get(f"paper_{method}_k", np.nan)
            if pd.notna(paper):
                ax.scatter(
                    x - 0.12 * side,
                    paper,
                    marker="*",
                    s=90,
                    facecolor="white",
                    edgecolor=color,
                    linewidth=1.2,
                    label=f"{method}: paper" if i == 0 else None,
                    zorder=5,
                )
        p = row.get("mcnemar_p", np.nan)
        if pd.notna(p):
            text = f"p = {p:.2g}\nb:c = {int(row['b'])}:{int(row['c'])}"
            ax.annotate(text, (i, top + 0.6), ha="center", va="bottom", fontsize=8)
    ax.set_xticks(
        range(n_rows),
        [f"{t} {r:g}" for t, r in zip(table["task"], table["chamfer_ratio"], strict=True)],
    )
    ax.set_xlim(-0.6, n_rows - 0.4)
    ax.set_ylim(-0.5, top + 3.2)
    ax.set_yticks(range(0, int(top) + 1, 2))
    ax.set_xlabel("task, chamfer-to-peg ratio")
    ax.set_ylabel(f"successes of {top:g}")
    what = (
        "each training seed's successes (dots), pooled over seeds with Wilson 95 % (squares),"
        " the paper (stars); p: McNemar, robust vs base"
    )
    ax.set_title(f"{title}\n{what}" if title else f"Table I: {what}", fontsize=9)
    ax.legend(fontsize=7, ncol=3, loc="upper center", bbox_to_anchor=(0.5, -0.16))
    return fig
