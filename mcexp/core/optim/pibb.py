"""PI-BB: black-box policy improvement with path-integral (soft-max) weights.

Each update samples ``R`` parameter vectors from ``N(mean, Σ)``, weights them by
``exp(−h (J − min J)/(max J − min J))`` (eliteness ``h``), and moves the mean to the weighted
average.  The exploration either decays (``Σ ← λ Σ``) or, with ``adapt_covariance``, is
re-estimated from the weighted samples around the previous mean (reward-weighted covariance
matrix adaptation), with its eigenvalues kept above ``sigma_floor²`` so that exploration never
collapses.  With ``elitist``, the best policy evaluated so far (``elite`` in :meth:`PIBB.tell`)
takes part in the weighted average as one more candidate, so the mean is never pulled away from
a better policy by a batch of worse samples (the paper selects the best rollout ``r*`` to update
``Θ*``, Section II-D).  With ``reuse = K``, the ``K`` best samples of the previous update keep
their place (and their costs) in this update's weighted average and only ``R − K`` new ones are
drawn, as PI² reuses its best roll-outs (Theodorou, Buchli, Schaal 2010): the costs must then be
deterministic and the scenarios the same in every update, as a training's are, so that a kept
cost is the one a fresh evaluation would give.

References: F. Stulp, O. Sigaud, "Path integral policy improvement with covariance matrix
adaptation", ICML 2012; F. Stulp, O. Sigaud, "Robot skill learning: from reinforcement learning
to evolution strategies", Paladyn 2013.
"""

from __future__ import annotations

import math

import numpy as np

from mcexp.core.errors import ParamError
from mcexp.core.optim._common import checked_batch, checked_start

__all__ = ["PIBB", "pibb_weights"]


def pibb_weights(costs: np.ndarray, eliteness: float) -> np.ndarray:
    """Normalised weights ``exp(−h (J − min J)/(max J − min J))``; uniform if all J are equal."""
    costs = np.asarray(costs, dtype=float)
    spread = costs.max() - costs.min()
    if spread <= 0:
        return np.full(costs.shape, 1.0 / costs.size)
    w = np.exp(-eliteness * (costs - costs.min()) / spread)
    return w / w.sum()


class PIBB:
    """PI-BB with an ask/tell interface over a flat parameter vector.

    Args:
        mean: initial mean ``(D,)``.
        sigma: initial exploration standard deviation, scalar or ``(D,)``.
        popsize: ``R``, samples per update.
        eliteness: ``h`` in the soft-max weights.
        covariance_decay: ``λ``, the factor applied to ``Σ`` after each update without
            adaptation.
        adapt_covariance: re-estimate ``Σ`` from the weighted samples.
        adaptation_rate: ``c`` in ``Σ ← (1 − c) Σ + c Σ_w`` when adapting; 1 replaces ``Σ``
            by the weighted estimate ``Σ_w``, smaller values keep the sharply peaked soft-max
            weights from collapsing the exploration in one update.
        sigma_floor: lower bound on the exploration standard deviation (on ``Σ``'s
            eigenvalues), scalar.
        elitist: include the ``elite`` passed to :meth:`tell` among the candidates.
        reuse: ``K``, the best samples of the previous update (new or kept) that take part in
            the next update with their costs; :meth:`ask` then draws ``R − K`` new ones
            (all ``R`` in the first update).

    The keyword options and their defaults are the config's (``conf/optimizer/pibb.yaml``
    sets ``elitist`` for the app): :mod:`mcexp.experiment.config` derives its schema from this
    signature, so every option can be set from the command line (``optimizer.sigma_floor=…``).
    """

    name = "pibb"

    def __init__(
        self,
        mean,
        sigma,
        *,
        popsize: int = 15,
        eliteness: float = 10.0,
        covariance_decay: float = 0.95,
        adapt_covariance: bool = False,
        adaptation_rate: float = 0.1,
        sigma_floor: float = 0.0,
        elitist: bool = False,
        reuse: int = 0,
    ):
        self._mean, sigma, self.popsize = checked_start(mean, sigma, popsize)
        if not (isinstance(reuse, int | np.integer) and 0 <= reuse <= self.popsize - 2):
            raise ParamError(
                "reuse",
                reuse,
                f"an integer in [0, {self.popsize - 2}] (popsize - 2: at least 2 new samples "
                "per update)",
            )
        if not (eliteness > 0 and math.isfinite(eliteness)):
            raise ParamError("eliteness", eliteness, "> 0 and finite")
        if not 0 < covariance_decay <= 1:
            raise ParamError("covariance_decay", covariance_decay, "in (0, 1]")
        if not 0 < adaptation_rate <= 1:
            raise ParamError("adaptation_rate", adaptation_rate, "in (0, 1]")
        if not (sigma_floor >= 0 and math.isfinite(sigma_floor)):
            raise ParamError("sigma_floor", sigma_floor, ">= 0 and finite")
        self.eliteness = float(eliteness)
        self.covariance_decay = float(covariance_decay)
        self.adapt_covariance = bool(adapt_covariance)
        self.adaptation_rate = float(adaptation_rate)
        self.sigma_floor = float(sigma_floor)
        self.elitist = bool(elitist)
        self.reuse = int(reuse)
        self.covariance = np.diag(sigma**2)
        self.updates = 0
        self.kept = np.empty((0, self._mean.size))
        self.kept_costs = np.empty(0)

    @property
    def mean(self) -> np.ndarray:
        """Current mean ``(D,)``."""
        return self._mean.copy()

    @property
    def sigma(self) -> np.ndarray:
        """Current per-dimension exploration standard deviation ``(D,)``."""
        return np.sqrt(np.diag(self.covariance))

    @property
    def n_new(self) -> int:
        """How many samples the next :meth:`ask` draws: ``R`` minus those kept."""
        return self.popsize - len(self.kept_costs)

    def ask(self, rng: np.random.Generator) -> np.ndarray:
        """:attr:`n_new` new samples from ``N(mean, Σ)``, shape ``(n_new, D)``."""
        vals, vecs = np.linalg.eigh(self.covariance)
        root = vecs * np.sqrt(np.maximum(vals, 0.0))
        eps = rng.standard_normal((self.n_new, self._mean.size))
        return self._mean + eps @ root.T

    def tell(self, samples, costs, elite: tuple[np.ndarray, float] | None = None) -> None:
        """Update mean and covariance from the new ``samples (n_new, D)`` and their
        ``costs (n_new,)``, with the samples kept from the previous update (``reuse``).

        ``elite``: ``(x (D,), J)``, the best policy evaluated so far; with ``elitist`` it joins
        the candidates of the weighted average (with ``reuse``, only if it is not one of them
        already); otherwise it is ignored.
        """
        samples, costs = checked_batch(samples, costs, self.n_new, self._mean.size)
        samples = np.concatenate([samples, self.kept])
        costs = np.concatenate([costs, self.kept_costs])
        best = np.argsort(costs, kind="stable")[: self.reuse]
        self.kept, self.kept_costs = samples[best].copy(), costs[best].copy()
        if self.elitist and elite is not None:
            x, j = elite
            x = np.asarray(x, dtype=float).reshape(1, -1)
            if x.shape[1] != self._mean.size or not np.isfinite(j):
                raise ValueError(f"elite must be ({self._mean.size},) with a finite cost")
            # Without reuse the elite always joins (an incumbent drawn in this very update then
            # counts twice, as every result so far was trained); with reuse it joins only when
            # it is not already a candidate, since the kept samples usually hold it.
            if not (self.reuse and (samples == x).all(axis=1).any()):
                samples = np.concatenate([samples, x])
                costs = np.append(costs, float(j))
        w = pibb_weights(costs, self.eliteness)
        if self.adapt_covariance:
            diff = samples - self._mean
            weighted = (w[:, None] * diff).T @ diff
            cov = (1 - self.adaptation_rate) * self.covariance + self.adaptation_rate * weighted
        else:
            cov = self.covariance_decay * self.covariance
        self._mean = w @ samples
        self.covariance = self._floor(0.5 * (cov + cov.T))
        self.updates += 1

    def _floor(self, cov: np.ndarray) -> np.ndarray:
        if self.sigma_floor == 0:
            return cov
        vals, vecs = np.linalg.eigh(cov)
        return (vecs * np.maximum(vals, self.sigma_floor**2)) @ vecs.T

    def get_state(self) -> tuple[dict, dict[str, np.ndarray]]:
        """``(meta, arrays)``: JSON-serialisable settings and the arrays of the distribution."""
        meta = {
            "type": self.name,
            "popsize": self.popsize,
            "eliteness": self.eliteness,
            "covariance_decay": self.covariance_decay,
            "adapt_covariance": self.adapt_covariance,
            "adaptation_rate": self.adaptation_rate,
            "sigma_floor": self.sigma_floor,
            "elitist": self.elitist,
            "reuse": self.reuse,
            "updates": self.updates,
        }
        arrays = {"mean": self._mean.copy(), "covariance": self.covariance.copy()}
        if self.reuse:
            arrays |= {"kept": self.kept.copy(), "kept_costs": self.kept_costs.copy()}
        return meta, arrays

    @classmethod
    def from_state(cls, meta: dict, arrays: dict) -> PIBB:
        """Rebuild from :meth:`get_state` output."""
        opts = {
            k: meta[k]
            for k in (
                "popsize",
                "eliteness",
                "covariance_decay",
                "adapt_covariance",
                "adaptation_rate",
                "sigma_floor",
            )
        }
        opts["elitist"] = bool(meta.get("elitist", False))
        opts["reuse"] = int(meta.get("reuse", 0))
        cov = np.asarray(arrays["covariance"], dtype=float)
        opt = cls(arrays["mean"], np.sqrt(np.diag(cov)), **opts)
        opt.covariance = cov.copy()
        opt.updates = int(meta["updates"])
        if opts["reuse"]:
            opt.kept = np.asarray(arrays["kept"], dtype=float).reshape(-1, opt._mean.size)
            opt.kept_costs = np.asarray(arrays["kept_costs"], dtype=float).ravel()
        return opt
