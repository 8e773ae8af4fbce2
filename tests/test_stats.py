"""The statistics of the report and the comparisons (:mod:`mcexp.analysis.stats`):
the exact McNemar test and the Wilson interval against their closed forms.

Every expectation is computed here independently (closed forms, hand-made trial outcomes),
not copied from the code under test.
"""

import math

import pytest
from report_helpers import (
    mcnemar_closed_form,
    wilson_closed_form,
)

from mcexp.analysis.stats import mcnemar, wilson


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
