"""The calibration's deviance of the paper's base counts: profiles per fitted quantity and the
surface over two of them.
"""

from __future__ import annotations

import itertools

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.patches import Rectangle
from matplotlib.ticker import FuncFormatter, NullFormatter

__all__ = ["calibration_profiles", "calibration_surface"]


def calibration_profiles(prof: pd.DataFrame, grid):
    """The calibration's profile deviance per fitted quantity (one panel each): the least
    binomial deviance of the paper's five base counts at each value, over the other
    quantities; the χ² 95 % line for 5 df (consistent with the paper) and the profile's
    1-df interval (minimum + 3.84)."""
    qs = grid.quantities
    fig, axes = plt.subplots(
        1, len(qs), figsize=(3.4 * len(qs) + 0.6, 3.2), squeeze=False, sharey=True
    )
    floor = float(prof["deviance"].min())
    for ax, q in zip(axes[0], qs, strict=True):
        sub = prof[prof["quantity"] == q.name].sort_values("value")
        scale = 1e3 if q.unit == "m" else 1.0
        ax.plot(sub["value"] * scale, sub["deviance"], "o-", color="#1b9e77", lw=1.5)
        ax.axhline(11.07, color="#d95f02", ls="--", lw=1, label="χ² 95 %, 5 df")
        ax.axhline(floor + 3.84, color="0.4", ls=":", lw=1, label="profile 95 % (min + 3.84)")
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.yaxis.set_minor_formatter(NullFormatter())
        unit = "mm" if q.unit == "m" else q.unit
        ax.set_xlabel(f"{q.name} ({unit})" if unit else q.name)
    axes[0][0].set_ylabel("deviance of the paper's base counts")
    axes[0][0].legend(fontsize=8, loc="upper right")
    fig.suptitle(
        "Calibration: profile deviance of the paper's five base counts (straight insertion)",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


def calibration_surface(surface: pd.DataFrame, a, b):
    """The deviance over two fitted quantities ``a`` and ``b`` (least over any third), the
    value written in each cell; cells at or under χ² 95 % on 5 df outlined."""
    xs = sorted(surface[b.name].unique())
    ys = sorted(surface[a.name].unique())
    grid = surface.pivot(index=a.name, columns=b.name, values="deviance").loc[ys, xs]
    fig, ax = plt.subplots(figsize=(1.6 + 0.9 * len(xs), 1.4 + 0.36 * len(ys)))
    image = ax.imshow(np.log10(grid.to_numpy()), origin="lower", aspect="auto", cmap="viridis_r")
    for i, j in itertools.product(range(len(ys)), range(len(xs))):
        d = grid.iloc[i, j]
        ax.text(
            j,
            i,
            f"{d:.0f}" if d >= 10 else f"{d:.1f}",
            ha="center",
            va="center",
            fontsize=7,
            color="white" if d > 30 else "black",
        )
        if d <= 11.07:
            ax.add_patch(Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, ec="#d95f02", lw=1.5))

    def label(q, v):
        return f"{v * 1e3:g}" if q.unit == "m" else f"{v:g}"

    ax.set_xticks(range(len(xs)), [label(b, v) for v in xs])
    ax.set_yticks(range(len(ys)), [label(a, v) for v in ys])
    ax.set_xlabel(f"{b.name} ({'mm' if b.unit == 'm' else b.unit or '-'})")
    ax.set_ylabel(f"{a.name} ({'mm' if a.unit == 'm' else a.unit or '-'})")
    ax.grid(False)
    fig.colorbar(image, ax=ax, label="log10 deviance")
    ax.set_title(
        "Deviance of the paper's base counts\n(outlined: ≤ 11.07, χ² 95 %, 5 df)", fontsize=9
    )
    fig.tight_layout()
    return fig
