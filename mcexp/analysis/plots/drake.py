"""The cross-simulator study's figures (``mcexp drake``): the capture curves of MuJoCo and
Drake, the capture law against both, and the replayed policies' successes in each.

Each takes the study's tables as they are written (``capture.csv``, ``capture_law.csv``,
``straight.csv``, ``agreement.csv``); nothing here simulates.
"""

from __future__ import annotations

import math

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

__all__ = ["agreement_figure", "capture_figure", "capture_law_figure"]

_STYLE = {"mujoco": ("-", "MuJoCo"), "drake": ("--", "Drake")}


def _rows(table: pd.DataFrame) -> list[tuple[str, float]]:
    return list(dict.fromkeys(zip(table["task"], table["chamfer_ratio"], strict=True)))


_REASON_COLOURS = {
    "success": "#1b9e77",
    "jammed": "#d95f02",
    "misaligned": "#7570b3",
    "other": "#bbbbbb",
}
"""Outcome colours of the capture grid: success, jammed, misaligned and every other reason
(diverged, unstable, dropped)."""


def capture_figure(grid: pd.DataFrame, law: pd.DataFrame | None = None):
    """One panel per Table I row: the straight insertion's outcome at each offset ``δx`` of
    the bore entrance (columns) for each tilt ``δθ`` and simulator (a strip each, MuJoCo
    above Drake), coloured by outcome; the dashed lines are the law's capture edges ``±c``."""
    rows = _rows(grid)
    tilts = sorted(grid["dtheta_deg"].round(6).unique())
    sims = [s for s in _STYLE if (grid["simulator"] == s).any()]
    classes = list(_REASON_COLOURS)
    cmap = matplotlib.colors.ListedColormap([_REASON_COLOURS[c] for c in classes])
    fig, axes = plt.subplots(
        1,
        len(rows),
        figsize=(2.9 * len(rows) + 1.2, 0.42 * len(tilts) * len(sims) + 1.9),
        sharey=True,
        squeeze=False,
    )
    labels = [f"δθ {t:+.1f}° {_STYLE[sim][1]}" for t in tilts for sim in sims]
    for ax, (task, ratio) in zip(axes[0], rows, strict=True):
        here = grid[(grid["task"] == task) & np.isclose(grid["chamfer_ratio"], ratio)]
        dx = np.sort(here["dx_mm"].unique())
        image = np.full((len(labels), len(dx)), np.nan)
        for i, (t, sim) in enumerate((t, sim) for t in tilts for sim in sims):
            g = here[(here["simulator"] == sim) & np.isclose(here["dtheta_deg"], t)]
            reason = g.set_index("dx_mm")["reason"].reindex(dx)
            image[i] = [
                classes.index(r if r in classes else "other") if isinstance(r, str) else np.nan
                for r in reason
            ]
        step = np.diff(dx).mean() if len(dx) > 1 else 1.0
        edges = np.concatenate([dx - step / 2, [dx[-1] + step / 2]])
        ax.pcolormesh(
            edges,
            np.arange(len(labels) + 1),
            image,
            cmap=cmap,
            vmin=-0.5,
            vmax=len(classes) - 0.5,
            edgecolors="white",
            linewidth=0.3,
        )
        for k in range(len(sims), len(labels), len(sims)):
            ax.axhline(k, color="k", lw=1.0)
        if law is not None and len(law):
            c = law[(law["task"] == task) & np.isclose(law["chamfer_ratio"], ratio)]
            if len(c):
                for x in (-1, 1):
                    ax.axvline(x * float(c["chamfer_mm"].iloc[0]), color="k", ls="--", lw=0.9)
        ax.set_title(f"{task} {ratio:g}", fontsize=9)
        ax.set_xlabel(r"entrance offset $\delta x$ (mm)")
        ax.grid(False)
    axes[0, 0].set_yticks(np.arange(len(labels)) + 0.5, labels, fontsize=7)
    axes[0, 0].invert_yaxis()
    handles = [plt.Rectangle((0, 0), 1, 1, color=_REASON_COLOURS[c], label=c) for c in classes]
    handles.append(plt.Line2D([], [], color="k", ls="--", label="±c (the law's capture)"))
    fig.legend(
        handles=handles,
        loc="lower center",
        ncol=len(handles),
        fontsize=8,
        frameon=False,
        bbox_to_anchor=(0.5, -0.02),
    )
    fig.suptitle(
        "The straight insertion against the bore entrance's offset and tilt: MuJoCo and Drake",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0.08, 1, 1))
    return fig


def capture_law_figure(law: pd.DataFrame | None, straight: pd.DataFrame | None):
    """The capture law ``P = 2Φ(c/σ) − 1`` against the chamfer ``c`` (σ the entrance's
    sideways standard deviation), with each simulator's straight-insertion rate on the
    calibration's pose trials (filled, its binomial standard error as the bar), the
    rate its capture curve gives under ``N(0, σ²)`` (open), and the paper's base counts of 20
    (black crosses)."""
    fig, ax = plt.subplots(figsize=(5.6, 3.8))
    table = law if law is not None and len(law) else straight
    sigma = float(table["sigma_mm"].iloc[0])  # the same lever on every row
    c_max = 1.3 * float(table["chamfer_mm"].max())
    c = np.linspace(0, c_max, 200)
    ax.plot(
        c,
        [math.erf(ci / (sigma * math.sqrt(2))) for ci in c],
        color="k",
        lw=1.2,
        label=f"law 2Φ(c/σ) − 1, σ = {sigma:.1f} mm",
    )
    colours = {"mujoco": "#1b9e77", "drake": "#d95f02"}
    offsets = {"mujoco": -0.4, "drake": 0.4}
    if straight is not None and len(straight):
        for sim in ("mujoco", "drake"):
            p = straight[sim] / straight["trials"]
            err = np.sqrt(p * (1 - p) / straight["trials"])
            ax.errorbar(
                straight["chamfer_mm"] + offsets[sim],
                p,
                yerr=err,
                fmt="o",
                color=colours[sim],
                label=f"{_STYLE[sim][1]}: straight insertion, calibration poses",
            )
        ax.scatter(
            straight["chamfer_mm"],
            straight["paper_base"] / 20,
            marker="x",
            color="k",
            zorder=5,
            label="paper: base successes / 20",
        )
    if law is not None and len(law):
        for sim, g in law.groupby("simulator", sort=False):
            ax.scatter(
                g["chamfer_mm"] + offsets.get(sim, 0),
                g["curve_rate"],
                marker="o",
                facecolors="none",
                edgecolors=colours.get(sim),
                label=f"{_STYLE[sim][1]}: capture curve under N(0, σ²)",
            )
    ax.set_xlabel("chamfer c (mm)")
    ax.set_ylabel("success rate")
    ax.set_ylim(0, 1)
    ax.set_xlim(0, c_max)
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title("The capture law in both simulators", fontsize=10)
    fig.tight_layout()
    return fig


def agreement_figure(agree: pd.DataFrame):
    """Per replayed group (row, method, the pads' μ): successes in MuJoCo and in Drake as a
    share of the group's trials, side by side; a star marks McNemar p < 0.05."""
    labels = []
    for r in agree.itertuples():
        label = f"{r.study} {r.task} {r.chamfer_ratio:g} {r.method}"
        if r.study == "friction":
            label += f" μ {r.mu:g}→{r.eval_mu:g}"
        labels.append(label)
    y = np.arange(len(agree))
    fig, ax = plt.subplots(figsize=(6.4, 0.28 * len(agree) + 1.4))
    h = 0.38
    ax.barh(y - h / 2, agree["mujoco"] / agree["trials"], h, color="#1b9e77", label="MuJoCo")
    ax.barh(y + h / 2, agree["drake"] / agree["trials"], h, color="#d95f02", label="Drake")
    for yi, p in zip(y, agree["p"], strict=True):
        if p < 0.05:
            ax.text(1.01, yi, "*", va="center", fontsize=10)
    ax.set_yticks(y, labels, fontsize=7)
    ax.invert_yaxis()
    ax.set_xlim(0, 1.05)
    ax.set_xlabel("successes / trials (each group's seeds pooled)")
    ax.legend(fontsize=8, loc="lower right")
    ax.set_title("Each policy on its own held-out trials: MuJoCo and Drake", fontsize=10)
    fig.tight_layout()
    return fig
