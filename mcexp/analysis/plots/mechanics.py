"""The model's mechanics: the friction term's region (Eq. c_fr), the pads' squeeze forces and
the nominal rollout's control paths (do the controls cross? Eq. c_st:dual).
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Rectangle

from mcexp.analysis.plots import signed
from mcexp.core import costs

__all__ = ["crossing_mm", "friction_region", "squeeze_forces", "trajectories"]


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
            + signed(f"{gap:+.3g} mm"),
            fontsize=9,
        )
        ax.set_xlabel("x (mm)")
        ax.set_aspect("equal", adjustable="datalim")
    axes[0].set_ylabel("y (mm)")
    axes[0].legend(fontsize=7, loc="best")
    fig.suptitle(f"{title}\n{paper}" if paper else title, fontsize=9)
    return fig
