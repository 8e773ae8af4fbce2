"""The samples-per-update rule (mcexp.analysis.samples) against hand-built validation tables
and an exact signed-rank p-value counted over every assignment of signs."""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest

from mcexp.analysis.samples import last_update, verdicts

ROWS = [("pih", 0.385), ("pih", 0.256), ("pih", 0.128), ("mmpih", 0.192), ("mmpih", 0.128)]


def curves(final: list[int], updates: int, per_update: int = 320) -> pd.DataFrame:
    """A validation table for the 15 robust jobs (5 rows x 3 seeds), each ending at its
    entry of ``final`` successes of 20 after ``updates`` updates, with a PPO job and an
    earlier update that must not count."""
    rows = []
    jobs = [(task, chamfer, seed) for task, chamfer in ROWS for seed in range(3)]
    for (task, chamfer, seed), k in zip(jobs, final, strict=True):
        for update, successes in ((0, 20 - k), (updates, k)):
            rows.append(
                {
                    "task": task,
                    "chamfer_ratio": chamfer,
                    "seed": seed,
                    "method": "robust",
                    "update": update,
                    "rollouts": update * per_update,
                    "successes": float(successes),
                    "trials": 20.0,
                }
            )
        rows.append({**rows[-1], "method": "ppo ×1", "successes": 20.0, "update": 99})
    return pd.DataFrame(rows)


def exact_greater(diff: np.ndarray) -> float:
    """P(W+ >= observed) over the 2^n equally likely signs of distinct, nonzero |diff|."""
    ranks = np.argsort(np.argsort(np.abs(diff))) + 1.0
    observed = ranks[diff > 0].sum()
    totals = [
        sum(r for r, s in zip(ranks, signs, strict=True) if s)
        for signs in itertools.product((False, True), repeat=len(diff))
    ]
    return float(np.mean(np.asarray(totals) >= observed))


def test_last_update_keeps_each_robust_jobs_final_update():
    last = last_update(curves([10] * 15, updates=24))
    assert len(last) == 15 and set(last["update"]) == {24}
    assert set(last["successes"]) == {10.0} and set(last["rollouts"]) == {7680}


def test_the_p_value_is_the_exact_signed_rank_tail():
    gains = [1, 2, 3, 4, 5, 6, 7, 8, -9, 10, 11, -12, 13, 14, 15]
    default = [2 if g > 0 else 18 for g in gains]
    option = [d + g for d, g in zip(default, gains, strict=True)]
    diff = np.asarray(option, dtype=float) - np.asarray(default, dtype=float)
    assert len(set(np.abs(diff))) == 15  # distinct magnitudes: scipy's exact path
    table = verdicts(curves(default, 24), {"more": curves(option, 48, 160)})
    (row,) = table.itertuples()
    assert row.p == pytest.approx(exact_greater(diff), rel=1e-9)
    assert (row.better, row.worse, row.level) == (13, 2, 0)
    assert row.successes == sum(option) and row.default_successes == sum(default)
    assert (row.updates, row.rollouts) == (48, 7680)


def test_the_most_successes_replace_the_default_only_when_paired_significant():
    default = [10] * 15
    # "broad" gains one success on 12 jobs; "lucky" gains 10 on two jobs and loses on none:
    # it has the most, but two jobs cannot make a paired test significant
    broad = [11] * 12 + [10] * 3
    lucky = [20, 20] + [10] * 13
    table = verdicts(curves(default, 24), {"broad": curves(broad, 48), "lucky": curves(lucky, 96)})
    table = table.set_index("option")
    assert table.loc["lucky", "successes"] == 170 > table.loc["broad", "successes"] == 162
    assert table.loc["lucky", "most"] and not table.loc["broad", "most"]
    assert table.loc["lucky", "p"] > 0.05 > table.loc["broad", "p"]
    assert not table["replaces"].any()
    table = verdicts(curves(default, 24), {"broad": curves(broad, 48)}).set_index("option")
    assert table.loc["broad", "p"] < 0.05 and table.loc["broad", "replaces"]


def test_an_option_level_on_every_job_has_p_one_and_never_replaces():
    table = verdicts(curves([7] * 15, 24), {"same": curves([7] * 15, 48)})
    assert table.loc[0, "p"] == 1.0 and table.loc[0, "level"] == 15
    assert table.loc[0, "most"] and not table.loc[0, "replaces"]


def test_an_option_missing_a_job_is_refused_by_name():
    option = curves([7] * 15, 48)
    option = option[~((option["task"] == "pih") & (option["seed"] == 2))]
    with pytest.raises(ValueError, match=r"'short' does not hold the default's jobs: missing"):
        verdicts(curves([7] * 15, 24), {"short": option})


def test_a_table_without_robust_curves_is_refused():
    table = curves([7] * 15, 24)
    with pytest.raises(ValueError, match=r"no 'robust' curves .* it has \['ppo ×1'\]"):
        last_update(table[table["method"] != "robust"])
