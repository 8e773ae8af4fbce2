"""CMA-ES through pycma's ``CMAEvolutionStrategy``, behind the ask/tell interface.

pycma draws its normal deviates through its ``randn`` option; here that option reads from the
``numpy.random.Generator`` handed to :meth:`CMAES.ask`, so no global random state is touched.

pycma's state has no documented JSON form, so the state is its *tape*: the settings, every
deviate pycma drew and every ``(samples, costs)`` told.  :meth:`CMAES.from_state` replays the
tape through a fresh ``CMAEvolutionStrategy``, which reproduces the internal state exactly
(pycma's updates are deterministic given its deviates and the told values).  The tape grows by
``R·D`` deviates and ``R·(D + 1)`` told numbers per update: kilobytes for a training.

Reference: N. Hansen, "The CMA evolution strategy: a tutorial", arXiv:1604.00772.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

import numpy as np

from mcexp.core.optim._common import checked_batch, checked_start

__all__ = ["CMAES"]

_QUIET = {"verbose": -9, "verb_log": 0, "verb_disp": 0, "seed": np.nan}
_NO_OPTIONS: Mapping[str, Any] = MappingProxyType({})


class CMAES:
    """CMA-ES (pycma) with an ask/tell interface over a flat parameter vector.

    Args:
        mean: initial mean ``(D,)``.
        sigma: initial step size, scalar or ``(D,)`` (the latter through pycma's ``CMA_stds``).
        popsize: ``R``, samples per update.
        options: ``cma.CMAOptions`` as a dict (JSON-serialisable values, for checkpoints);
            none by default (a read-only empty mapping);
        **more: further options, merged into ``options``.

    The keyword options and their defaults are the config's (``conf/optimizer/cmaes.yaml``):
    :mod:`mcexp.experiment.config` derives its schema from this signature.
    """

    name = "cmaes"

    def __init__(
        self, mean, sigma, *, popsize: int = 15, options: Mapping[str, Any] = _NO_OPTIONS, **more
    ):
        mean, sigma, self.popsize = checked_start(mean, sigma, popsize)
        self._init = {"mean": mean, "sigma": sigma}
        self.options = {**options, **more}
        self._draws: list[np.ndarray] = []
        self._told: list[tuple[np.ndarray, np.ndarray]] = []
        self._pending = False
        self._rng: np.random.Generator | None = None
        self._replay: list[np.ndarray] | None = None
        opts = {**self.options, **_QUIET, "popsize": self.popsize, "randn": self._randn}
        if np.ptp(sigma) > 0:
            opts["CMA_stds"] = sigma / sigma.max()
        # pycma is imported here, not with the module: it brings SciPy's statistics and
        # Matplotlib's pyplot (2.3 s of every process's start on a 2-core VM), which a
        # process that never builds a CMA-ES (a PI-BB job, the CLI, a notebook) does not need.
        import cma

        try:
            self.es = cma.CMAEvolutionStrategy(mean, float(sigma.max()), opts)
        except ValueError as err:
            raise ValueError(f"CMAES: bad pycma option: {err}") from None

    def _randn(self, *shape) -> np.ndarray:
        if self._replay is not None:
            return self._replay.pop(0).reshape(shape)
        if self._rng is None:
            raise RuntimeError("CMAES drew random numbers outside ask(rng)")
        draw = self._rng.standard_normal(shape)
        self._draws.append(draw.copy())
        return draw

    @property
    def mean(self) -> np.ndarray:
        """Current mean ``(D,)``."""
        return np.array(self.es.mean, dtype=float)

    @property
    def sigma(self) -> np.ndarray:
        """Current per-dimension standard deviation of the sampling distribution ``(D,)``."""
        return self.es.sigma * np.asarray(self.es.sigma_vec * self.es.dC**0.5, dtype=float)

    @property
    def updates(self) -> int:
        return len(self._told)

    def ask(self, rng: np.random.Generator) -> np.ndarray:
        """``R`` samples from the current distribution, shape ``(R, D)``."""
        self._rng = rng
        try:
            samples = np.array(self.es.ask(), dtype=float)
        finally:
            self._rng = None
        self._pending = True
        return samples

    def tell(self, samples, costs, elite: tuple[np.ndarray, float] | None = None) -> None:
        """Update the distribution from ``samples (R, D)`` and their ``costs (R,)``.

        ``elite`` is accepted for the common interface and not used: CMA-ES keeps its own
        evolution paths (pycma's ``CMA_elitist`` option makes it elitist).
        """
        samples, costs = checked_batch(samples, costs, self.popsize, self._init["mean"].size)
        self.es.tell(list(samples), list(costs))
        self._told.append((samples.copy(), costs.copy()))
        self._pending = False

    def get_state(self) -> tuple[dict, dict[str, np.ndarray]]:
        """``(meta, arrays)``: settings plus the tape of deviates and told values."""
        dim = self._init["mean"].size
        meta = {
            "type": self.name,
            "popsize": self.popsize,
            "options": self.options,
            "draw_shapes": [list(d.shape) for d in self._draws],
            "pending_ask": self._pending,
            "updates": self.updates,
        }
        arrays = {
            "mean0": self._init["mean"].copy(),
            "sigma0": self._init["sigma"].copy(),
            "draws": np.concatenate([d.ravel() for d in self._draws])
            if self._draws
            else np.zeros(0),
            "told_samples": np.array([s for s, _ in self._told]).reshape(-1, self.popsize, dim),
            "told_costs": np.array([c for _, c in self._told]).reshape(-1, self.popsize),
        }
        return meta, arrays

    @classmethod
    def from_state(cls, meta: dict, arrays: dict) -> CMAES:
        """Rebuild from :meth:`get_state` output by replaying the tape."""
        opt = cls(
            arrays["mean0"], arrays["sigma0"], popsize=int(meta["popsize"]), **meta["options"]
        )
        flat = np.asarray(arrays["draws"], dtype=float)
        sizes = [int(np.prod(s)) for s in meta["draw_shapes"]]
        if sum(sizes) != flat.size:
            raise ValueError("CMAES state is inconsistent: draw_shapes do not match draws")
        chunks = np.split(flat, np.cumsum(sizes)[:-1]) if sizes else []
        opt._replay = [c.copy() for c in chunks]
        opt._draws = [c.reshape(s) for c, s in zip(chunks, meta["draw_shapes"], strict=True)]
        try:
            for samples, costs in zip(arrays["told_samples"], arrays["told_costs"], strict=True):
                opt.es.ask()
                opt.es.tell(list(samples), list(costs))
                opt._told.append((np.array(samples), np.array(costs)))
            if meta["pending_ask"]:
                opt.es.ask()
                opt._pending = True
        except IndexError:
            raise ValueError("CMAES state is inconsistent: the tape ran out of deviates") from None
        if opt._replay:
            raise ValueError("CMAES state is inconsistent: deviates left over after replay")
        opt._replay = None
        return opt
