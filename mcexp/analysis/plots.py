"""Every figure of the report, as PNG and SVG, with units, legends and the paper's symbols.

Functions take plain data (arrays, DataFrames, trajectories) and return a matplotlib Figure;
:func:`save` writes it.  Nothing here simulates or reads job folders.  The backend is left to
matplotlib (a file backend on a headless machine, inline in a notebook).
"""

from __future__ import annotations

import itertools
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.patches import Rectangle
from matplotlib.ticker import FuncFormatter, NullFormatter

from mcexp.core import costs
from mcexp.core.costs import COMPONENTS
from mcexp.core.paper import successes

__all__ = [
    "calibration_profiles",
    "calibration_surface",
    "crossing_mm",
    "friction_region",
    "gap_bars",
    "gap_label",
    "learning_curve",
    "pool_gaps",
    "rollout_curves",
    "save",
    "sensitivity_heatmap",
    "squeeze_forces",
    "stamp",
    "success_map",
    "success_scatter",
    "table1_seeds",
    "trajectories",
]

plt.rcParams.update(
    {
        "figure.dpi": 110,
        "savefig.dpi": 150,
        "font.size": 10,
        "axes.grid": True,
        "grid.alpha": 0.3,
        "svg.hashsalt": "mcexp",
    }
)

_COLORS = {"base": "#d95f02", "robust": "#1b9e77", "robust_dr": "#7570b3"}


def save(fig, stem: str | Path) -> list[Path]:
    """Write ``stem.png`` and ``stem.svg``; close the figure."""
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = [stem.parent / f"{stem.name}.png", stem.parent / f"{stem.name}.svg"]
    for path in paths:
        fig.savefig(
            path, bbox_inches="tight", metadata={"Date": None} if path.suffix == ".svg" else None
        )
    plt.close(fig)
    return paths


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
    ax.set_xlabel("update")
    ax.set_ylabel(r"cost, $\alpha_i \times$ term (dimensionless)")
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


def friction_region(
    mus,
    *,
    r: float,
    half_width: float,
    half_height: float,
    d0: float = 1e-3,
    threshold: float = 10.0,
    extent: float = 0.04,
):
    """Where ``C^fr_1 < threshold`` in the plane of the left pad's control ``u_1`` (Eq. c_fr),
    for each ``μ``, with the grasped part drawn (the paper's Fig. compare friction, left).

    ``r``: contact distance from the grasp centre; ``half_width``/``half_height``: the grasped
    part's half extent (m), drawn translucent so the part of the region inside it shows.
    """
    mus = list(mus)
    fig, axes = plt.subplots(1, len(mus), figsize=(3.4 * len(mus), 3.3), sharey=True)
    axes = np.atleast_1d(axes)
    c1 = np.array([-r, 0.0])
    n1 = np.array([-1.0, 0.0])
    x = np.linspace(c1[0] - extent / 2, c1[0] + extent, 301)
    y = np.linspace(-extent, extent, 301)
    gx, gy = np.meshgrid(x, y)
    u = np.stack([gx, gy], -1)
    for ax, mu in zip(axes, mus, strict=True):
        cost = costs.friction_cost(mu, n1, u, c1, d0)
        ax.contourf(
            gx * 1e3,
            gy * 1e3,
            cost < threshold,
            levels=[-0.5, 0.5, 1.5],
            colors=["#3b5b92", "#f2d13c"],
            alpha=0.85,
        )
        ax.add_patch(
            Rectangle(
                (-half_width * 1e3, -half_height * 1e3),
                2 * half_width * 1e3,
                2 * half_height * 1e3,
                fc="#7fc97f",
                ec="k",
                lw=1,
                alpha=0.55,
            )
        )
        ax.plot(*(c1 * 1e3), "ko", ms=4)
        ax.annotate(r"$c_1$", c1 * 1e3, xytext=(-14, 6), textcoords="offset points")
        ax.set_title(rf"$\mu = {mu:g}$: $C^{{fr}}_1 < {threshold:g}$ (yellow)", fontsize=9)
        ax.set_xlabel(r"$u_{1x}$ (mm)")
        ax.set_aspect("equal")
        ax.set_xlim(x[0] * 1e3, x[-1] * 1e3)
    axes[0].set_ylabel(r"$u_{1y}$ (mm)")
    fig.suptitle(
        "Friction term: where the left pad's control keeps the contact force in its cone "
        "(the paper's Fig. compare friction, left)",
        fontsize=9,
    )
    return fig


def squeeze_forces(
    series: dict[str, tuple[np.ndarray, np.ndarray]],
    title: str = "Pad squeeze (normal) force over the nominal rollout",
    paper: str = "",
):
    """Pad normal (squeeze) force over time, one line per policy and pad (its mean over the
    rollout in the legend): ``label → (t, F (n, 2))``; ``paper``: what the paper reports,
    under the title."""
    fig, ax = plt.subplots(figsize=(6, 3.4))
    ax.set_title(f"{title}\n{paper}" if paper else title, fontsize=9)
    for label, (t, force) in series.items():
        (line,) = ax.plot(t, force[:, 0], label=f"{label}, pad 1 (mean {force[:, 0].mean():.3g} N)")
        ax.plot(
            t,
            force[:, 1],
            ls="--",
            color=line.get_color(),
            label=f"{label}, pad 2 (mean {force[:, 1].mean():.3g} N)",
        )
    ax.set_xlabel("time (s)")
    ax.set_ylabel("squeeze (normal) force (N)")
    ax.legend(fontsize=7)
    return fig


def crossing_mm(u: np.ndarray, pivots: np.ndarray) -> float:
    """The least signed separation of the controls along the grasp axis over a rollout,
    ``min_t (u_1 - u_2)·(c_1 - c_2) / |c_1 - c_2|`` in mm, with the pad pivots as the contacts
    ``c_i``: negative where the controls cross (the unstable mode of Eq. c_st:dual).
    ``u``, ``pivots``: (n, 2, 2) in m."""
    axis = pivots[:, 0] - pivots[:, 1]
    gap = np.einsum("nk,nk->n", u[:, 0] - u[:, 1], axis) / np.linalg.norm(axis, axis=1)
    return float(1e3 * gap.min())


def trajectories(
    series: dict[str, dict[str, np.ndarray]],
    *,
    every: int = 25,
    title: str = "Nominal rollout: control set-points, pad pivots and the object's path",
    paper: str = "",
):
    """Control paths ``u_1, u_2`` and the object's path, one panel per policy; each panel
    says whether its controls cross (:func:`crossing_mm`); ``paper``: what the paper
    reports, under the title.

    ``series``: label → ``{"u": (n, 2, 2), "z": (n, 3), "pivots": (n, 2, 2)}`` (m, rad).
    """
    fig, axes = plt.subplots(
        1, len(series), figsize=(3.6 * len(series), 3.9), sharey=True, layout="constrained"
    )
    axes = np.atleast_1d(axes)
    for ax, (label, data) in zip(axes, series.items(), strict=True):
        u, z, piv = data["u"] * 1e3, data["z"] * 1e3, data["pivots"] * 1e3
        for i, color in ((0, "#e41a1c"), (1, "#377eb8")):
            ax.plot(u[:, i, 0], u[:, i, 1], color=color, label=rf"$u_{i + 1}$")
            ax.plot(
                piv[:, i, 0], piv[:, i, 1], color=color, ls=":", lw=1, label=f"pad {i + 1} pivot"
            )
        ax.plot(z[:, 0], z[:, 1], "k-", lw=1.5, label=r"object $(z_x, z_y)$")
        for k in range(0, len(z), every):
            ax.plot([piv[k, 0, 0], piv[k, 1, 0]], [piv[k, 0, 1], piv[k, 1, 1]], color="0.6", lw=0.6)
        gap = crossing_mm(data["u"], data["pivots"])
        state = "controls cross" if gap < 0 else "controls do not cross"
        ax.set_title(
            f"{label}: {state}\n"
            + r"least $(u_1 - u_2)\cdot\hat{c}$ = "
            + _signed(f"{gap:+.3g} mm"),
            fontsize=9,
        )
        ax.set_xlabel("x (mm)")
        ax.set_aspect("equal", adjustable="datalim")
    axes[0].set_ylabel("y (mm)")
    axes[0].legend(fontsize=7, loc="best")
    fig.suptitle(f"{title}\n{paper}" if paper else title, fontsize=9)
    return fig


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
    tables.table1`): each seed's successes (points, ties side by side), the pooled count per seed
    with its Wilson 95 % interval (bar), the paper's count (star), base and robust side by side, and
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


def _signed(text: str) -> str:
    return text.replace("-", "\u2212")


def gap_label(key: str, value: float, level: str = "") -> str:
    """A one-at-a-time level of a proxy range with its unit: ``value`` is the signed offset
    of ``gaps.csv`` (a fraction for relative ranges, m, s or degrees), e.g. "k_c −20 %",
    "latency 20 ms", "camera bias x +0.5 mm"; ``value`` NaN (differs between policies):
    the name and ``level``."""
    name = _GAP_NAMES.get(key, key)
    if not np.isfinite(value):
        return f"{name} {level}".strip()
    if key in _GAP_RELATIVE:
        return _signed(f"{name} {100 * value:+.0f} %")
    if key in ("grasp_offset", "camera_bias_xy"):
        return _signed(f"{name} {1e3 * value:+.3g} mm")
    if key == "latency":
        return f"{name} {1e3 * value:.3g} ms"
    if key == "setpoint_noise":
        return f"{name} {1e3 * value:.3g} mm"
    if key == "camera_bias_theta_deg":
        return _signed(f"{name} {value:+.3g}°")
    return _signed(f"{name} {value:+.3g}")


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
                    _signed(f"{int(c):+d}"),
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


def stamp(fig, text: str):
    """Write ``text`` (what made the figure: its command, commit and machine) small along the
    figure's bottom edge; returns the figure."""
    fig.text(0.01, -0.02, text, fontsize=6.5, color="0.35", ha="left", va="top")
    return fig
