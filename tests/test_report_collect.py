"""Reading job folders into the jobs table (:mod:`mcexp.analysis.report.collect`):
older folders' frame and flatness, and the book's pick of one seed.

Every expectation is computed here independently (closed forms, hand-made trial outcomes),
not copied from the code under test.
"""

import json

import pytest
from report_helpers import (
    outcomes,
    write_cell,
    write_job,
)

from mcexp.analysis.report.collect import collect
from mcexp.analysis.report.tables import (
    table1,
)
from mcexp.notebook import by_method


def test_older_job_folders_get_their_frame_and_flatness(tmp_path):
    legacy = ("frame", "flat_curve", "improvement")
    write_job(tmp_path, "old", method="base", success=outcomes(5), flat=True, drop=legacy)
    write_job(tmp_path, "old", method="robust", success=outcomes(5), drop=legacy)
    df = collect([tmp_path]).set_index("method")
    assert list(df["frame"]) == ["entrance", "entrance"]
    # the fake curves fall from 10 to 9.8 (flat) or to 4.0
    assert df.loc["base", "improvement"] == pytest.approx((10 - 9.8) / 10)
    assert df.loc["robust", "improvement"] == pytest.approx((10 - 4) / 10)
    assert bool(df.loc["base", "flat_curve"]) and not bool(df.loc["robust", "flat_curve"])
    assert table1(collect([tmp_path])).empty
    assert table1(collect([tmp_path]), frame="entrance").loc[0, "base_flat"] == 1


def test_by_method_picks_one_seed(tmp_path):
    write_cell(tmp_path, "pih")
    jobs = by_method(tmp_path / "pih", chamfer_ratio=0.385, seed=1)
    assert set(jobs) == {"base", "robust"}
    for method, job in jobs.items():
        metrics = json.loads((job / "metrics.json").read_text())
        assert (metrics["seed"], metrics["method"]) == (1, method)
    with pytest.raises(ValueError, match="seed=0"):
        by_method(tmp_path / "pih", chamfer_ratio=0.385)
    write_job(tmp_path, "old", method="base", success=outcomes(3), frame=None)
    assert set(by_method(tmp_path / "old", frame="entrance")) == {"base"}
