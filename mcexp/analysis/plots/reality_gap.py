"""The reality gap: the proxy world's ranges one at a time (``gaps.csv``), pooled over training
seeds, and which of them hurts which policy.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from mcexp.analysis.plots import signed
from mcexp.core.paper import successes

__all__ = ["gap_bars", "gap_label", "pool_gaps"]


_GAP_NAMES = {
    "pad_mu": "pad μ",
    "hole_mu": "hole μ",
    "kc": "k_c",
    "damping": "damping",
    "mass": "mass",
    "grasp_offset": "grasp offset",
    "latency": "latency",
    "setpoint_noise": "set-point noise σ",
    "camera_bias_xy": "camera bias x",
    "camera_bias_theta_deg": "camera bias θ",
}


_GAP_RELATIVE = ("pad_mu", "hole_mu", "kc", "damping", "mass")


_GAP_METHODS = ("base", "robust", "robust_dr")


_POLICY = ["task", "chamfer_ratio", "method"]


def gap_label(key: str, value: float, level: str = "") -> str:
    """A one-at-a-time level of a proxy range with its unit: ``value`` is the signed offset
    of ``gaps.csv`` (a fraction for relative ranges, m, s or degrees), e.g. "k_c −20 %",
    "latency 20 ms", "camera bias x +0.5 mm"; ``value`` NaN (differs between policies):
    the name and ``level``."""
    name = _GAP_NAMES.get(key, key)
    if not np.isfinite(value):
        return f"{name} {level}".strip()
    if key in _GAP_RELATIVE:
        return signed(f"{name} {100 * value:+.0f} %")
    if key in ("grasp_offset", "camera_bias_xy"):
        return signed(f"{name} {1e3 * value:+.3g} mm")
    if key == "latency":
        return f"{name} {1e3 * value:.3g} ms"
    if key == "setpoint_noise":
        return f"{name} {1e3 * value:.3g} mm"
    if key == "camera_bias_theta_deg":
        return signed(f"{name} {value:+.3g}°")
    return signed(f"{name} {value:+.3g}")


def pool_gaps(gaps: pd.DataFrame, study: str | None = "table1", frame: str | None = "target"):
    """The rows of ``gaps.csv`` (one per job, range and level) of one ``study`` and ``frame``
    (where the table has those columns; None: any) pooled over training seeds: one row per
    policy (task, chamfer ratio, method), range ``key`` and ``level``, in the file's order of
    ranges, with ``value`` (NaN where the policies' jobs differ), summed ``success``,
    ``sim_success`` and ``trials``, ``seeds``, ``change`` = success − sim_success, and
    ``label`` (:func:`gap_label`)."""
    for column, wanted in (("study", study), ("frame", frame)):
        if wanted is not None and column in gaps:
            gaps = gaps[gaps[column] == wanted]
    if gaps.empty:
        raise ValueError(f"no gap rows of study {study} and frame {frame}")
    cols = [*_POLICY, "key", "level"]
    order = {
        kl: i for i, kl in enumerate(dict.fromkeys(zip(gaps["key"], gaps["level"], strict=True)))
    }
    pooled = (
        gaps.groupby(cols, sort=False)
        .agg(
            value_min=("value", "min"),
            value_max=("value", "max"),
            success=("success", "sum"),
            sim_success=("sim_success", "sum"),
            trials=("trials", "sum"),
            seeds=("seed", "nunique"),
        )
        .reset_index()
    )
    same = np.isclose(pooled["value_min"], pooled["value_max"], rtol=1e-9, atol=0)
    pooled["value"] = pooled["value_min"].where(same, np.nan)
    pooled = pooled.drop(columns=["value_min", "value_max"])
    for col in ("success", "sim_success", "trials", "seeds"):
        pooled[col] = pooled[col].astype(int)
    pooled["change"] = pooled["success"] - pooled["sim_success"]
    values = pooled.groupby(["key", "level"])["value"]
    common = values.transform(lambda v: v.iloc[0] if np.allclose(v, v.iloc[0]) else np.nan)
    pooled["label"] = [
        gap_label(k, v, lv) for k, v, lv in zip(pooled["key"], common, pooled["level"], strict=True)
    ]
    pooled["_order"] = [order[kl] for kl in zip(pooled["key"], pooled["level"], strict=True)]
    return (
        pooled.sort_values([*_POLICY, "_order"], kind="stable")
        .drop(columns="_order")
        .reset_index(drop=True)
    )


def _gap_grid(pooled: pd.DataFrame, rows) -> tuple[list, list]:
    """The panel grid: (task, ratio) rows (``rows`` first, then by task and falling ratio)
    and methods (base, robust, robust_dr, then any other)."""
    have = list(dict.fromkeys(zip(pooled["task"], pooled["chamfer_ratio"], strict=True)))
    first = [r for r in (rows or []) if r in have]
    rest = sorted((r for r in have if r not in first), key=lambda r: (r[0], -r[1]))
    methods = list(pooled["method"].unique())
    methods = [m for m in _GAP_METHODS if m in methods] + sorted(
        m for m in methods if m not in _GAP_METHODS
    )
    return first + rest, methods


def gap_bars(
    gaps: pd.DataFrame, path: str | Path | None = None, *, rows=None, title=None, real=None
):
    """Which gap hurts which policy: one panel per policy (a Table I row × method; rows down,
    methods across), one horizontal bar per proxy range and level (that range alone at its
    extreme, everything else the model), the change in successes against the same trials in
    sim pooled over training seeds (:func:`pool_gaps`), with a zero line.

    ``gaps``: rows of ``gaps.csv`` (those of other studies, e.g. the friction cross-test, and
    other frames are left out); ``rows``: the order of (task, chamfer ratio) rows (e.g. the
    paper's); ``real``: (task, chamfer ratio) → the paper's real-world (base, robust)
    successes of 20, in the titles of those panels; ``path``: also write the figure there
    (PNG by its suffix) and close it.
    """
    pooled = pool_gaps(gaps)
    grid, methods = _gap_grid(pooled, rows)
    levels = list(dict.fromkeys(pooled["label"]))
    n_trials = set(pooled["trials"])
    reach = max(1, int(pooled["change"].abs().max()))
    fig, axes = plt.subplots(
        len(grid),
        len(methods),
        figsize=(1.6 + 3.3 * len(methods), 0.9 + (0.17 * len(levels) + 0.75) * len(grid)),
        sharex=True,
        sharey=True,
        squeeze=False,
        layout="constrained",
    )
    y = np.arange(len(levels))
    for (i, (task, ratio)), (j, method) in itertools.product(enumerate(grid), enumerate(methods)):
        ax = axes[i, j]
        g = pooled[
            (pooled["task"] == task)
            & (pooled["chamfer_ratio"] == ratio)
            & (pooled["method"] == method)
        ].set_index("label")
        ax.set_yticks(y, levels, fontsize=7)
        if g.empty:
            ax.set_title(f"{task} {ratio:g} {method}: not measured", fontsize=8)
            continue
        change = g["change"].reindex(levels)
        colors = ["#b2182b" if c < 0 else "#2166ac" for c in change.fillna(0)]
        ax.barh(y, change.fillna(0), color=colors, height=0.7)
        for yy, c in zip(y, change, strict=True):
            if pd.notna(c) and c != 0:
                ax.text(
                    c + (0.02 * reach if c > 0 else -0.02 * reach),
                    yy,
                    signed(f"{int(c):+d}"),
                    va="center",
                    ha="left" if c > 0 else "right",
                    fontsize=6,
                )
        ax.axvline(0, color="k", lw=0.8)
        sim, n = int(g["sim_success"].iloc[0]), int(g["trials"].iloc[0])
        seeds = int(g["seeds"].max())
        text = f"{task} {ratio:g} {method}: sim {sim}/{n} ({seeds} seed{'s' * (seeds != 1)})"
        paper = successes(task, ratio, method, real) if real else None
        if paper is not None:
            text += f"\nthe paper's real world: {paper}/20"
        ax.set_title(text, fontsize=8)
        ax.tick_params(axis="x", labelsize=7)
        ax.grid(axis="y", visible=False)
    axes[0, 0].set_xlim(-1.25 * reach, 1.25 * reach)
    axes[0, 0].set_ylim(len(levels) - 0.5, -0.5)  # the first range on top
    of = f"of {n_trials.pop()} trials" if len(n_trials) == 1 else "of the trials in each title"
    fig.supxlabel(f"change in successes vs sim ({of})", fontsize=9)
    fig.suptitle(
        title
        or "The proxy's ranges one at a time, each at its extreme (everything else the model):"
        "\nchange in successes against the same test trials in sim, pooled over training seeds",
        fontsize=10,
    )
    if path is not None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(path, bbox_inches="tight")
        plt.close(fig)
    return fig
