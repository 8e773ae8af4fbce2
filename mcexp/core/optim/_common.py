"""Validation shared by the optimisers."""

from __future__ import annotations

import numpy as np

from mcexp.core.errors import ParamError


def checked_start(mean, sigma, popsize) -> tuple[np.ndarray, np.ndarray, int]:
    """Checked ``mean (D,)``, per-dimension ``sigma (D,)`` and ``popsize``; a bad ``sigma`` or
    ``popsize`` raises :class:`~mcexp.core.errors.ParamError` naming it."""
    mean = np.asarray(mean, dtype=float).ravel().copy()
    if mean.size == 0 or not np.all(np.isfinite(mean)):
        raise ValueError("mean must be a non-empty vector of finite numbers")
    given = np.asarray(sigma, dtype=float)
    sigma = np.broadcast_to(given, mean.shape).copy()
    if not np.all(sigma > 0) or not np.all(np.isfinite(sigma)):
        raise ParamError("sigma", given.tolist(), "> 0 and finite (a scalar or one per dimension)")
    if not (isinstance(popsize, int | np.integer) and popsize >= 2):
        raise ParamError("popsize", popsize, "an integer >= 2 (R, samples per update)")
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
