"""Reading job folders into the jobs table (:mod:`mcexp.analysis.report.collect`):
older folders' frame and flatness, the book's pick of one seed, and the folders of
``mcexp calibration`` and ``mcexp transfer`` read or refused.

Every expectation is computed here independently (closed forms, hand-made trial outcomes),
not copied from the code under test.
"""

import json
import re

import pandas as pd
import pytest
from report_helpers import outcomes, write_cell, write_job

from mcexp.analysis.report.collect import collect, read_best, read_transfer
from mcexp.analysis.report.tables import table1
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


def test_the_calibration_folder_needs_its_best_json(tmp_path):
    assert read_best(None) is None
    with pytest.raises(
        ValueError, match=re.escape(f"no best.json in {tmp_path}: run mcexp calibration")
    ):
        read_best(tmp_path)
    (tmp_path / "best.json").write_text(json.dumps({"cell": {"k_c": 800.0}}))
    assert read_best(tmp_path) == {"cell": {"k_c": 800.0}}


def test_a_transfer_folder_is_read_or_refused_naming_what_it_lacks(tmp_path):
    with pytest.raises(
        ValueError, match=r"no trials_proxy\.csv in .*: write it with mcexp transfer"
    ):
        read_transfer(tmp_path)
    trials = pd.DataFrame({"sweep": ["pih"], "job": ["a"], "trial": [0], "success": [True]})
    trials.drop(columns="trial").to_csv(tmp_path / "trials_proxy.csv", index=False)
    with pytest.raises(ValueError, match="no column trial"):
        read_transfer(tmp_path)
    trials.to_csv(tmp_path / "trials_proxy.csv", index=False)
    got, gaps, summary = read_transfer(tmp_path)
    assert got.equals(trials) and gaps is None and summary == {}
    pd.DataFrame({"key": ["kc"], "level": ["low"], "value": [-0.2], "success": [3]}).to_csv(
        tmp_path / "gaps.csv", index=False
    )
    with pytest.raises(ValueError, match=r"gaps\.csv: no column sim_success"):
        read_transfer(tmp_path)
    (tmp_path / "gaps.csv").unlink()
    (tmp_path / "transfer.json").write_text(json.dumps({"world": {"kc": 0.2}}))
    assert read_transfer(tmp_path)[2] == {"world": {"kc": 0.2}}
