"""The statistics that the report, the comparisons and the predictions share: Wilson
intervals, the exact McNemar test, the one-sided signed-rank test, and the pairing of two
policies' trials on their index (one seed, or pooled over training seeds)."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd
from scipy.stats import binomtest, wilcoxon

__all__ = [
    "ALPHA",
    "PHYSICS",
    "as_bool",
    "mcnemar",
    "paired_discordant",
    "pooled_discordant",
    "signed_rank_greater",
    "wilson",
]

PHYSICS = (
    "pad1_mu_factor",
    "pad2_mu_factor",
    "hole_mu_factor",
    "kc1_factor",
    "kc2_factor",
    "damping1_factor",
    "damping2_factor",
    "mass_factor",
    "grasp_offset_mm",
    "latency_steps",
)
"""The drawn physics columns of a proxy trial (``trials_proxy.csv``)."""
ALPHA = 0.05
"""Target: robust beats base on every row at this McNemar level."""


def wilson(k: int, n: int, confidence: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a success rate ``k/n`` (scipy's ``binomtest``)."""
    if n <= 0:
        return math.nan, math.nan
    ci = binomtest(int(k), int(n)).proportion_ci(confidence_level=confidence, method="wilson")
    return float(ci.low), float(ci.high)


def mcnemar(b: int, c: int) -> float:
    """Two-sided exact McNemar p-value of ``b`` against ``c`` discordant pairs (1 if none)."""
    if b + c == 0:
        return 1.0
    return float(binomtest(int(b), int(b + c), 0.5).pvalue)


def signed_rank_greater(diff) -> float:
    """One-sided Wilcoxon signed-rank p-value that the paired differences ``diff`` are
    positive (zeros dropped, SciPy's default; 1 where every difference is zero)."""
    diff = np.asarray(diff, dtype=float)
    return float(wilcoxon(diff, alternative="greater").pvalue) if np.any(diff != 0) else 1.0


def as_bool(values: pd.Series) -> pd.Series:
    if values.dtype == object:
        return values.astype(str).str.strip().str.lower().isin(["true", "1", "1.0"])
    return values.astype(bool)


def paired_discordant(
    base: pd.DataFrame, robust: pd.DataFrame, names: tuple[str, str] = ("base", "robust")
) -> tuple[int, int, int]:
    """Pair two ``trials.csv`` tables on ``trial``: ``(b, c, pairs)`` with ``b`` trials where
    robust succeeds and base fails, ``c`` where base succeeds and robust fails.

    Warns where the pairs' hole poses (or, for proxy trials, their drawn physics) differ;
    ``names`` name the two in the warning."""
    pose = [c for c in ("dx_mm", "dy_mm", "dtheta_deg") if c in base and c in robust]
    physics = [c for c in PHYSICS if c in base and c in robust]
    pairs = base[["trial", "success", *pose, *physics]].merge(
        robust[["trial", "success", *pose, *physics]],
        on="trial",
        suffixes=("_base", "_robust"),
        validate="1:1",
    )
    for columns, what in ((pose, "hole poses"), (physics, "proxy physics")):
        for c in columns:
            if not np.allclose(pairs[f"{c}_base"], pairs[f"{c}_robust"], atol=1e-6):
                warnings.warn(
                    f"paired trials differ in {c}: {names[0]} and {names[1]} were not tested "
                    f"on the same {what}",
                    stacklevel=2,
                )
                break
    ok_b, ok_r = as_bool(pairs["success_base"]), as_bool(pairs["success_robust"])
    return int((ok_r & ~ok_b).sum()), int((ok_b & ~ok_r).sum()), len(pairs)


def pooled_discordant(
    first: dict, second: dict, names: tuple[str, str] = ("base", "robust")
) -> dict:
    """Discordant pairs of ``second`` against ``first`` pooled over the seeds both have
    (each a dict seed → trials table, paired on ``trial`` by :func:`paired_discordant`):
    ``paired_seeds``, ``paired_trials``, ``b`` where the second succeeds and the first
    fails, ``c`` the reverse (both NaN without a seed in common), and the exact McNemar
    ``p`` of the pooled counts (NaN without a seed in common)."""
    seeds = sorted(set(first) & set(second))
    row = {"paired_seeds": len(seeds), "paired_trials": 0, "b": 0, "c": 0}
    if not seeds:
        row.update(b=math.nan, c=math.nan)
    for seed in seeds:
        b, c, pairs = paired_discordant(first[seed], second[seed], names=names)
        row["b"] += b
        row["c"] += c
        row["paired_trials"] += pairs
    row["p"] = mcnemar(row["b"], row["c"]) if seeds else math.nan
    return row
