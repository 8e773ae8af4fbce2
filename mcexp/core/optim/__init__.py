"""Black-box optimisers with one ask/tell interface.

An optimiser sees only a flat parameter vector of length ``D`` (the DMP's ``K·P`` weights):

- ``ask(rng)`` → samples ``(R, D)``, drawing every random number from the
  ``numpy.random.Generator`` passed in;
- ``tell(samples, costs)`` with ``costs`` of shape ``(R,)`` (lower is better);
- ``mean``: the current distribution mean, the policy a training returns;
- ``get_state()`` → ``(meta, arrays)``: a JSON-serialisable dict and a dict of arrays for an
  NPZ file; :func:`from_state` rebuilds an optimiser that continues exactly where it was.

:class:`PIBB` is PI-BB (Stulp & Sigaud), the paper's BBO; :class:`CMAES` wraps pycma.
"""

from __future__ import annotations

from mcexp.core.optim.cmaes import CMAES
from mcexp.core.optim.pibb import PIBB

__all__ = ["CMAES", "OPTIMIZERS", "PIBB", "from_state", "make_optimizer"]

OPTIMIZERS = {"pibb": PIBB, "cmaes": CMAES}


def make_optimizer(name: str, mean, sigma, **options):
    """Build the optimiser called ``name`` (``"pibb"`` or ``"cmaes"``)."""
    try:
        cls = OPTIMIZERS[name]
    except KeyError:
        raise ValueError(f"unknown optimizer {name!r}; accepted: {sorted(OPTIMIZERS)}") from None
    return cls(mean, sigma, **options)


def from_state(meta: dict, arrays: dict):
    """Rebuild an optimiser from ``get_state()`` output (after a JSON + NPZ round trip)."""
    name = meta.get("type")
    if name not in OPTIMIZERS:
        raise ValueError(f"optimizer state has type {name!r}; accepted: {sorted(OPTIMIZERS)}")
    return OPTIMIZERS[name].from_state(meta, arrays)
