"""The sensitivity probe's success rate as heat maps over two grid axes (``probe.csv``)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

__all__ = ["sensitivity_heatmap"]


def _heat_ticks(df: pd.DataFrame, column: str, values) -> list[str]:
    """Tick labels of a sensitivity heat map's axis."""
    if column == "lever_mm":
        frames = df.groupby("lever_mm")["frame"].first()
        return [f"{frames[v]} {v:+.0f}" for v in values]
    if column == "sigma_theta_scale" and "sigma_theta_deg" in df:
        deg = df.groupby(column)["sigma_theta_deg"].first()
        return [f"×{v:g}\n({deg[v]:.3g}°)" for v in values]
    if column == "sigma_xy_scale" and "sigma_xy_mm" in df:
        mm = df.groupby(column)["sigma_xy_mm"].first()
        return [f"×{v:g} ({mm[v]:.3g} mm)" for v in values]
    return [f"{v:g}" for v in values]


_HEAT_LABELS = {
    "lever_mm": "frame of the pose error\n(lever h above the entrance, mm)",
    "sigma_theta_scale": "σθ scale (× the camera's 3.63°)",
    "sigma_xy_scale": "σx = σy scale\n(× the camera's 0.34 mm)",
}


def sensitivity_heatmap(
    df: pd.DataFrame,
    *,
    x: str = "sigma_theta_scale",
    y: str = "lever_mm",
    title: str = "",
    xlabel: str | None = None,
    ylabel: str | None = None,
    paper: dict[float, str] | None = None,
):
    """Success rate of the sensitivity probe over two grid axes, one panel per chamfer ratio
    (largest first), the rate written in each cell; ``paper``: chamfer ratio → the paper's
    number for that panel, under its title.

    ``df``: rows of ``probe.csv`` of one task (columns ``chamfer_ratio``, ``successes``,
    ``trials``, ``x``, ``y``; cells that share ``x`` and ``y`` are pooled).
    """
    ratios = sorted(df["chamfer_ratio"].unique(), reverse=True)
    xs = sorted(df[x].unique())
    ys = sorted(df[y].unique(), reverse=True)
    fig, axes = plt.subplots(
        1,
        len(ratios),
        figsize=(
            1.6 + max(2.4, 0.85 * len(xs) + 0.6) * len(ratios),
            max(3.0, 1.8 + 0.5 * len(ys)),
        ),
        sharey=True,
        squeeze=False,
        layout="constrained",
    )
    axes = axes[0]
    image = None
    for ax, ratio in zip(axes, ratios, strict=True):
        sums = df[df["chamfer_ratio"] == ratio].groupby([y, x])[["successes", "trials"]].sum()
        rate = (sums["successes"] / sums["trials"]).unstack(x).reindex(index=ys, columns=xs)
        values = rate.to_numpy(dtype=float)
        image = ax.imshow(values, vmin=0, vmax=1, cmap="viridis", aspect="auto")
        for (i, j), value in np.ndenumerate(values):
            if np.isfinite(value):
                ax.text(
                    j,
                    i,
                    f"{value:.2f}",
                    ha="center",
                    va="center",
                    fontsize=8,
                    color="white" if value < 0.6 else "black",
                )
        ax.grid(False)
        ax.set_xticks(range(len(xs)), _heat_ticks(df, x, xs), fontsize=8)
        ax.set_yticks(range(len(ys)), _heat_ticks(df, y, ys), fontsize=8)
        note = (paper or {}).get(round(float(ratio), 3))
        ax.set_title(f"chamfer ratio {ratio:g}" + (f"\n{note}" if note else ""), fontsize=9)
    fig.supxlabel(xlabel or _HEAT_LABELS.get(x, x), fontsize=9)
    fig.supylabel(ylabel or _HEAT_LABELS.get(y, y), fontsize=9)
    fig.colorbar(image, ax=list(axes), label="success rate", shrink=0.9)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig
