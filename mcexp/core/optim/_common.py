"""Validation shared by the optimisers."""

from __future__ import annotations

import numpy as np


def checked_start(mean, sigma, popsize) -> tuple[np.ndarray, np.ndarray, int]:
    """Checked ``mean (D,)``, per-dimension ``sigma (D,)`` and ``popsize``."""
    mean = np.asarray(mean, dtype=float).ravel().copy()
    if mean.size == 0 or not np.all(np.isfinite(mean)):
        raise ValueError("mean must be a non-empty vector of finite numbers")
    sigma = np.broadcast_to(np.asarray(sigma, dtype=float), mean.shape).copy()
    if not np.all(sigma > 0) or not np.all(np.isfinite(sigma)):
        raise ValueError(f"sigma must be > 0 and finite (scalar or one per dimension), got {sigma}")
    if not (isinstance(popsize, int | np.integer) and popsize >= 2):
        raise ValueError(
            f"popsize (R, rollouts per update) must be an integer >= 2, got {popsize!r}"
        )
    return mean, sigma, int(popsize)


def checked_batch(samples, costs, popsize: int, dim: int) -> tuple[np.ndarray, np.ndarray]:
    """Checked ``samples (R, D)`` and finite ``costs (R,)`` passed to ``tell``."""
    samples = np.asarray(samples, dtype=float)
    costs = np.asarray(costs, dtype=float)
    if samples.shape != (popsize, dim):
        raise ValueError(f"samples must have shape ({popsize}, {dim}), got {samples.shape}")
    if costs.shape != (popsize,):
        raise ValueError(f"costs must have shape ({popsize},), got {costs.shape}")
    if not np.all(np.isfinite(costs)):
        raise ValueError("costs must be finite; give diverged rollouts a finite penalty")
    return samples, costs
