"""Robust DMP–BBO training (Section II-D, Fig. onelevel of the paper).

Scenario hole poses are drawn once per job (:mod:`mcexp.core.uncertainty`); each update asks the
optimiser for ``R`` weight vectors (fewer after the first where PI-BB reuses its best), simulates
them and the current mean on all ``S`` scenarios in one batch, forms ``J_r = Σ_s p_s J_r,s``
(Eq. eq:cost) and tells the optimiser.

The training keeps an *incumbent*: the best policy evaluated so far, mean or sample (the paper
selects the best rollout ``r*`` to update ``Θ*``).  The simulation is deterministic and the
scenarios are fixed, so an incumbent's cost is exact, and the policy a training returns never
costs more than the one it started from.  Training stops after ``updates`` updates, or once the
incumbent has improved by less than ``tol`` (relative) over the last ``patience`` updates *and*
the optimiser has concentrated (its exploration shrunk to :data:`SHRUNK` of where it began)
*and* the incumbent has improved by at least :data:`FLAT` on its start.  A plateau while the
search is still broad is not convergence, and a flat curve trains to the last update and is
flagged.
"""

from __future__ import annotations

import logging
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from tqdm import tqdm

from mcexp.core.costs import COMPONENTS

if TYPE_CHECKING:  # the objective simulates; the training loop only calls it
    from mcexp.experiment.objective import Objective

__all__ = ["FLAT", "SHRUNK", "Interrupted", "TrainState", "converged", "improvement", "train"]

FLAT = 0.05
"""A learning curve whose incumbent improves by less than this fraction of its start is flat."""
SHRUNK = 0.25
"""Convergence needs the exploration at most this fraction of its first update's."""

log = logging.getLogger(__name__)


class Interrupted(Exception):
    """Raised by an ``on_update`` callback of :func:`train` to stop a training after an update
    as if its process were killed there: :func:`train` lets it through, and a job run again
    resumes from the checkpoint of that update."""


@dataclass
class TrainState:
    """Everything a training needs to continue exactly: the optimiser, the generator it
    draws from, the learning curve so far (one dict per update), the incumbent (the best
    policy evaluated so far, flat ``(D,)``, and its cost) and the incumbent after every update
    (``incumbents``, one ``(D,)`` each).  A training is deterministic, so the one stopped
    after ``k`` updates is exactly this one's first ``k``: ``incumbents[k - 1]`` is the policy
    it returns, whatever the stopping rule (what :mod:`mcexp.studies.convergence` reads)."""

    optimizer: object
    rng: np.random.Generator
    curve: list[dict] = field(default_factory=list)
    best_theta: np.ndarray | None = None
    best_cost: float = np.inf
    incumbents: list[np.ndarray] = field(default_factory=list)

    @property
    def updates_done(self) -> int:
        return len(self.curve)

    def offer(self, thetas: np.ndarray, costs: np.ndarray) -> None:
        """Make the cheapest of ``thetas (n, D)`` the incumbent if it beats the current one."""
        i = int(np.argmin(costs))
        if costs[i] < self.best_cost:
            self.best_theta, self.best_cost = np.array(thetas[i], dtype=float), float(costs[i])


def improvement(curve: list[dict]) -> float:
    """Fraction by which the incumbent's cost fell from the start (update 1's mean policy)."""
    if not curve:
        return 0.0
    start, best = curve[0]["mean_total"], curve[-1]["best_total"]
    return float((start - best) / abs(start)) if start else 0.0


def converged(curve: list[dict], tol: float, patience: int, shrunk: float = SHRUNK) -> bool:
    """The stopping rule on a learning curve (see the module docstring); ``shrunk = 1``
    drops the exploration condition."""
    if len(curve) <= patience or improvement(curve) < FLAT:
        return False
    if curve[-1]["sigma"] > shrunk * curve[0]["sigma"]:
        return False
    then, now = curve[-patience - 1]["best_total"], curve[-1]["best_total"]
    return bool(then - now <= tol * abs(then))


def train(
    objective: Objective,
    state: TrainState,
    *,
    updates: int,
    tol: float = 1e-3,
    patience: int = 10,
    shrunk: float = SHRUNK,
    on_update: Callable[[TrainState], None] | None = None,
    progress: bool | None = None,
) -> TrainState:
    """Run updates from ``state`` until convergence or ``updates``; returns the final state.

    ``on_update`` is called after every update (checkpointing).  An exception it raises ends
    the training there, the state complete up to that update, as a kill after its checkpoint
    would: :class:`Interrupted` is the one for that (how the tests stop a job after update
    ``k`` in-process and resume it).  ``progress``: a tqdm bar over updates showing the cost
    (default: when stderr is a terminal; otherwise a log line every 10 updates).
    """
    opt, shape = state.optimizer, objective.dmp.shape
    bar = progress if progress is not None else sys.stderr.isatty()
    with tqdm(
        total=updates, initial=state.updates_done, disable=not bar, desc="updates", unit="upd"
    ) as pbar:
        while state.updates_done < updates and not converged(state.curve, tol, patience, shrunk):
            samples = opt.ask(state.rng)  # R, or fewer where the optimiser reuses some
            r, mean = len(samples), opt.mean
            batch = np.concatenate([samples, mean[None]])
            ev = objective.evaluate(batch.reshape(r + 1, *shape))
            state.offer(batch, ev.weighted)
            opt.tell(samples, ev.weighted[:r], elite=(state.best_theta, state.best_cost))
            state.curve.append(_curve_row(state, ev, objective.weights, r, opt))
            state.incumbents.append(state.best_theta.copy())
            pbar.update(1)
            pbar.set_postfix(cost=f"{state.best_cost:.4g}")
            if not bar and (state.updates_done % 10 == 0 or state.updates_done == 1):
                row = state.curve[-1]
                log.info(
                    "update %d: mean cost %.5g, best sample %.5g, best so far %.5g",
                    row["update"],
                    row["mean_total"],
                    row["best_sample"],
                    row["best_total"],
                )
            if on_update is not None:
                on_update(state)
    return state


def _curve_row(state: TrainState, ev, weights: np.ndarray, r: int, opt) -> dict:
    """One learning-curve row: the rollouts this update simulated (its ``r`` new samples and
    the mean, on every scenario), the mean policy's cost by component (p_s-weighted), the best
    and median new sample, the incumbent's cost, diverged rollouts, exploration."""
    row = {"update": state.updates_done + 1, "simulated": (r + 1) * len(weights)}
    for name in COMPONENTS:
        values = ev.total[r] if name == "total" else ev.components[name][r]
        row[f"mean_{name}"] = float(values @ weights)
    row["best_sample"] = float(ev.weighted[:r].min())
    row["median_sample"] = float(np.median(ev.weighted[:r]))
    row["best_total"] = state.best_cost
    row["diverged"] = int(ev.diverged.sum())
    row["sigma"] = float(np.mean(opt.sigma))
    return row
