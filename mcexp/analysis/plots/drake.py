"""The cross-simulator study's figures (``mcexp drake``): the capture curves of MuJoCo and
Drake, the capture law against both, and the replayed policies' successes in each.

Each takes the study's tables as they are written (``capture.csv``, ``capture_law.csv``,
``straight.csv``, ``agreement.csv``); nothing here simulates.
"""

from __future__ import annotations

import math

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

__all__ = ["agreement_figure", "capture_figure", "capture_law_figure"]

_STYLE = {"mujoco": ("-", "MuJoCo"), "drake": ("--", "Drake")}
_TILT_COLOURS = ("#7570b3", "#1b9e77", "#d95f02", "#e7298a", "#66a61e")


def _rows(table: pd.DataFrame) -> list[tuple[str, float]]:
    return list(dict.fromkeys(zip(table["task"], table["chamfer_ratio"], strict=True)))


def capture_figure(grid: pd.DataFrame, law: pd.DataFrame | None = None):
    """One panel per Table I row: the straight insertion's success (0 or 1) against the bore
    entrance's offset ``δx``, a line per tilt ``δθ`` and simulator (MuJoCo solid, Drake
    dashed, Drake drawn a little lower so that equal curves stay apart); the band is the
    law's capture ``|δx| < c``."""
    rows = _rows(grid)
    fig, axes = plt.subplots(
        1, len(rows), figsize=(2.9 * len(rows) + 0.6, 3.3), sharey=True, squeeze=False
    )
    tilts = sorted(grid["dtheta_deg"].round(6).unique())
    colour = {t: _TILT_COLOURS[i % len(_TILT_COLOURS)] for i, t in enumerate(tilts)}
    for ax, (task, ratio) in zip(axes[0], rows, strict=True):
        here = grid[(grid["task"] == task) & np.isclose(grid["chamfer_ratio"], ratio)]
        if law is not None and len(law):
            c = law[(law["task"] == task) & np.isclose(law["chamfer_ratio"], ratio)]
            if len(c):
                chamfer = float(c["chamfer_mm"].iloc[0])
                ax.axvspan(-chamfer, chamfer, color="0.85", zorder=0)
        for sim, (ls, _) in _STYLE.items():
            shift = -0.06 if sim == "drake" else 0.0
            for t in tilts:
                g = here[(here["simulator"] == sim) & np.isclose(here["dtheta_deg"], t)]
                g = g.sort_values("dx_mm")
                ax.step(
                    g["dx_mm"],
                    g["success"].astype(float) + shift,
                    where="mid",
                    ls=ls,
                    color=colour[t],
                    lw=1.3,
                )
        ax.set_title(f"{task} {ratio:g}", fontsize=9)
        ax.set_xlabel(r"entrance offset $\delta x$ (mm)")
        ax.set_ylim(-0.2, 1.15)
    axes[0, 0].set_yticks([0, 1], ["fails", "inserts"])
    handles = [plt.Line2D([], [], color=colour[t], lw=1.3, label=f"δθ = {t:+.1f}°") for t in tilts]
    handles += [plt.Line2D([], [], color="k", ls=ls, label=name) for ls, name in _STYLE.values()]
    handles.append(plt.Rectangle((0, 0), 1, 1, color="0.85", label="|δx| < c (the law)"))
    fig.legend(
        handles=handles,
        loc="lower center",
        ncol=len(handles),
        fontsize=8,
        frameon=False,
        bbox_to_anchor=(0.5, -0.04),
    )
    fig.suptitle(
        "The straight insertion against the bore entrance's offset and tilt: MuJoCo and Drake",
        fontsize=10,
    )
    fig.tight_layout(rect=(0, 0.06, 1, 1))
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
