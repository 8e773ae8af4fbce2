"""Robust DMP–BBO training (Section II-D, Fig. onelevel of the paper).

Scenario hole poses are drawn once per job from ``N(z̄_tgt, Σ_tgt)``; each update asks the
optimiser for ``R`` weight vectors, simulates all ``R × S`` rollouts (plus the current mean's
``S``) in one batch, forms ``J_r = Σ_s p_s J_r,s`` (Eq. eq:cost) and tells the optimiser.
Training stops when the mean's cost changes by less than ``tol`` (relative) for ``patience``
updates in a row, or after ``updates`` updates.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from tqdm import tqdm

from mcexp.costs import COMPONENTS
from mcexp.objective import Objective

__all__ = [
    "CAMERA_SIGMA_THETA_DEG",
    "CAMERA_SIGMA_XY",
    "TrainState",
    "pose_sigma",
    "sample_poses",
    "train",
]

CAMERA_SIGMA_XY = 0.34e-3
"""The paper's camera: σx = σy = 0.34 mm (Section V-D)."""
CAMERA_SIGMA_THETA_DEG = 3.63
"""The paper's camera: σθ = 3.63°."""

log = logging.getLogger(__name__)


def pose_sigma(sigma_xy: float, sigma_theta_deg: float) -> np.ndarray:
    """Standard deviations ``(σx, σy, σθ)`` of the hole pose (m, m, rad)."""
    return np.array([sigma_xy, sigma_xy, np.deg2rad(sigma_theta_deg)])


def sample_poses(
    rng: np.random.Generator, estimate: np.ndarray, sigma: np.ndarray, n: int
) -> np.ndarray:
    """``n`` hole poses ``z_tgt,s ~ N(z̄_tgt, diag(σ²))``, shape ``(n, 3)``.

    Each sample stands for probability ``p_s = 1/n`` of the distribution it was drawn from.
    """
    return np.asarray(estimate, dtype=float) + rng.standard_normal((n, 3)) * sigma


@dataclass
class TrainState:
    """Everything a training needs to continue exactly: the optimiser, the generator it
    draws from, and the learning curve so far (one dict per update)."""

    optimizer: object
    rng: np.random.Generator
    curve: list[dict] = field(default_factory=list)

    @property
    def update(self) -> int:
        return len(self.curve)


def _converged(curve: list[dict], tol: float, patience: int) -> bool:
    if len(curve) <= patience:
        return False
    costs = np.array([row["mean_total"] for row in curve[-patience - 1 :]])
    change = np.abs(np.diff(costs)) / np.maximum(np.abs(costs[:-1]), 1e-12)
    return bool(np.all(change < tol))


def train(
    objective: Objective,
    state: TrainState,
    *,
    updates: int,
    tol: float = 1e-3,
    patience: int = 5,
    on_update: Callable[[TrainState], None] | None = None,
    progress: bool | None = None,
) -> TrainState:
    """Run updates from ``state`` until convergence or ``updates``; returns the final state.

    ``on_update`` is called after every update (checkpointing).  ``progress``: a tqdm bar
    over updates showing the cost (default: when stderr is a terminal; otherwise a log line
    every 10 updates).
    """
    opt, shape = state.optimizer, objective.dmp.shape
    r = opt.popsize
    bar = progress if progress is not None else sys.stderr.isatty()
    with tqdm(
        total=updates, initial=state.update, disable=not bar, desc="updates", unit="upd"
    ) as pbar:
        while state.update < updates and not _converged(state.curve, tol, patience):
            samples = opt.ask(state.rng)
            batch = np.concatenate([samples, opt.mean[None]]).reshape(r + 1, *shape)
            ev = objective.evaluate(batch)
            opt.tell(samples, ev.weighted[:r])
            state.curve.append(_curve_row(state.update + 1, ev, objective.weights, r, opt))
            pbar.update(1)
            pbar.set_postfix(cost=f"{state.curve[-1]['mean_total']:.4g}")
            if not bar and (state.update % 10 == 0 or state.update == 1):
                log.info(
                    "update %d: mean cost %.5g, best sample %.5g",
                    state.update,
                    state.curve[-1]["mean_total"],
                    state.curve[-1]["best_sample"],
                )
            if on_update is not None:
                on_update(state)
    return state


def _curve_row(update: int, ev, weights: np.ndarray, r: int, opt) -> dict:
    """One learning-curve row: the mean policy's cost by component (p_s-weighted), the best
    and median sample, diverged rollouts, exploration."""
    row = {"update": update}
    for name in COMPONENTS:
        values = ev.total[r] if name == "total" else ev.components[name][r]
        row[f"mean_{name}"] = float(values @ weights)
    row["best_sample"] = float(ev.weighted[:r].min())
    row["median_sample"] = float(np.median(ev.weighted[:r]))
    row["diverged"] = int(ev.diverged.sum())
    row["sigma"] = float(np.mean(opt.sigma))
    return row
