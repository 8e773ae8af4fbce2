"""The report's folder (:mod:`mcexp.analysis.report.build`): both Table I frames, the seeds
figure, the scatters' seed, and the times table.

Every expectation is computed here independently (closed forms, hand-made trial outcomes),
not copied from the code under test.
"""

import json

import pandas as pd
from report_helpers import CELL, CELL_B, CELL_C, outcomes, write_cell, write_job

from mcexp.analysis.plots import success
from mcexp.analysis.report.build import report, stage_times
from mcexp.analysis.report.tables import PAPER_TABLE1


def test_report_writes_both_tables_the_seeds_figure_and_the_times(tmp_path, monkeypatch):
    results = tmp_path / "results"
    write_cell(results, "pih")
    write_job(results, "mmpih", task="mmpih", ratio=0.192, method="base", success=outcomes(8))
    write_job(
        results, "mmpih", task="mmpih", ratio=0.192, method="robust", success=outcomes(9), flat=True
    )
    for method, k in (("base", 4), ("robust", 6)):
        write_job(results, "pih_entrance", method=method, success=outcomes(k), frame="entrance")
    # seed order on disk must not decide which policy the scatters show
    scattered, papers = {}, {}
    real = success.success_scatter

    def spy(trials, what, paper):
        scattered.update(trials)
        papers[what] = paper
        return real(trials, what, paper)

    monkeypatch.setattr(success, "success_scatter", spy)
    out = tmp_path / "report"
    written = report([results], out)
    assert written["table1_rows"] == 2 and written["table1_entrance_rows"] == 1
    for name in ("table1", "table1_entrance"):
        for suffix in (".csv", ".md", ".tex"):
            assert (out / f"{name}{suffix}").stat().st_size > 100
    assert (out / "figures" / "table1_seeds.png").stat().st_size > 10_000
    assert (out / "figures" / "table1_seeds.svg").exists()
    assert "27/60" in (out / "table1.md").read_text()
    assert "4/20" in (out / "table1_entrance.md").read_text()
    assert "27/60" not in (out / "table1_entrance.md").read_text()
    t1 = pd.read_csv(out / "table1.csv")
    assert list(t1["b"]) == [CELL_B, 1] and list(t1["c"]) == [CELL_C, 0]
    text = (out / "report.md").read_text()
    assert "## Table I (simulation, pose error on the target pose z_tgt, the paper's model)" in text
    assert "505 mm lever" in text and "moves it sideways by nothing" in text
    assert "## Targets" in text and "## Flat training curves" in text
    assert "`mmpih/frame=target,method=robust,seed=0,task.chamfer_ratio=0.192`" in text
    for sweep, jobs in (("pih", 6), ("mmpih", 2), ("pih_entrance", 2)):
        assert f"| {sweep} | {jobs} |" in text
    assert "figures/table1_seeds.png" in text
    # the scatters show seed 0 of the target frame
    assert {"base, seed 0", "robust, seed 0"} <= set(scattered)
    assert list(scattered["base, seed 0"]["success"]) == list(CELL[0][0])
    # beside each panel, the paper's count of that row and method
    base, robust = PAPER_TABLE1[("mmpih", 0.192)]
    assert papers["mmpih, chamfer ratio 0.192"] == {"base, seed 0": base, "robust, seed 0": robust}
    assert len(list((out / "figures" / "curves").glob("*.png"))) == 10


def test_the_times_table_sums_a_probe_grid_and_reads_the_maps_timing(tmp_path):
    grid = tmp_path / "results" / "sensitivity"
    grid.mkdir(parents=True)
    walls = [12.0, 30.0, 48.0]
    pd.DataFrame({"task": ["pih"] * 3, "wall_s": walls}).to_csv(grid / "probe.csv", index=False)
    maps = tmp_path / "maps"
    maps.mkdir()
    (maps / "timing.json").write_text(json.dumps({"stage": "maps", "jobs": 7, "wall_s": 150.0}))
    rows = stage_times([tmp_path / "results"], maps)
    assert rows == [
        f"| sensitivity probe grid | 3 cells | {sum(walls) / 60:.1f} | – |",
        "| maps | 7 | 2.5 | – |",
    ]
    assert stage_times([tmp_path / "results"], None) == rows[:1]
