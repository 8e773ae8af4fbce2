"""The statistics of the report and the comparisons (:mod:`mcexp.analysis.stats`):
the exact McNemar test and the Wilson interval against their closed forms, and the
discordant pairs pooled over training seeds against counts made here.

Every expectation is computed here independently (closed forms, hand-made trial outcomes),
not copied from the code under test.
"""

import math

import numpy as np
import pandas as pd
import pytest
from report_helpers import mcnemar_closed_form, outcomes, wilson_closed_form

from mcexp.analysis.stats import mcnemar, pooled_discordant, wilson


def test_mcnemar_is_the_exact_binomial_test():
    # b = 8, c = 1: P(X <= 1 | n = 9, 1/2) doubled
    assert mcnemar(8, 1) == pytest.approx(2 * (math.comb(9, 0) + math.comb(9, 1)) / 2**9)
    assert mcnemar(1, 8) == pytest.approx(mcnemar(8, 1))
    for b, c in [(0, 5), (3, 3), (10, 2), (0, 1), (19, 7)]:
        assert mcnemar(b, c) == pytest.approx(mcnemar_closed_form(b, c)), (b, c)
    assert mcnemar(0, 0) == 1.0


@pytest.mark.parametrize(("k", "n"), [(1, 20), (6, 20), (17, 20), (40, 60), (3, 7)])
def test_wilson_matches_the_closed_form(k, n):
    assert wilson(k, n) == pytest.approx(wilson_closed_form(k, n), rel=1e-9)


def test_wilson_edges():
    assert wilson(0, 20)[0] == pytest.approx(0, abs=1e-12)
    assert wilson(0, 20)[1] == pytest.approx(wilson_closed_form(0, 20)[1])
    assert wilson(20, 20)[1] == pytest.approx(1, abs=1e-12)
    assert all(math.isnan(v) for v in wilson(0, 0))


def trials(ok, order=None):
    """A trials table of the outcomes ``ok`` (row order ``order``), poses alike for all."""
    n = len(ok)
    t = pd.DataFrame({"trial": np.arange(n), "success": ok, "dx_mm": np.linspace(-1, 1, n)})
    return t if order is None else t.iloc[order].reset_index(drop=True)


def test_pooled_discordant_sums_the_seeds_both_have():
    # seed 0: first 0-9, second 0-15 (b 6, c 0); seed 1: first 0-11, second 4-19 (b 8, c 4);
    # seed 2 only in first, seed 3 only in second: neither is paired
    first = {0: outcomes(10), 1: outcomes(12), 2: outcomes(20)}
    second = {0: outcomes(16), 1: outcomes(16, first=4), 3: outcomes(0)}
    b = sum(int((second[s] & ~first[s]).sum()) for s in (0, 1))
    c = sum(int((first[s] & ~second[s]).sum()) for s in (0, 1))
    assert (b, c) == (6 + 8, 0 + 4)
    reverse = np.arange(20)[::-1]  # pairs are matched on the trial, not on the row
    got = pooled_discordant(
        {s: trials(ok) for s, ok in first.items()},
        {s: trials(ok, reverse if s == 1 else None) for s, ok in second.items()},
    )
    assert got == {
        "paired_seeds": 2,
        "paired_trials": 40,
        "b": b,
        "c": c,
        "p": pytest.approx(mcnemar_closed_form(b, c)),
    }


def test_pooled_discordant_without_a_common_seed_is_not_measured():
    got = pooled_discordant({0: trials(outcomes(3))}, {1: trials(outcomes(5))})
    assert (got["paired_seeds"], got["paired_trials"]) == (0, 0)
    assert all(math.isnan(got[k]) for k in ("b", "c", "p"))


def test_pooled_discordant_names_the_pair_whose_poses_differ():
    shifted = trials(outcomes(5)).assign(dx_mm=lambda t: t["dx_mm"] + 0.5)
    with pytest.warns(UserWarning, match="robust and robust_dr were not tested on the same hole"):
        pooled_discordant({0: trials(outcomes(5))}, {0: shifted}, ("robust", "robust_dr"))
