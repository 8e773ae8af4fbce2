"""Table I over training seeds: pooled counts, Wilson intervals, paired McNemar tests, the
frames kept apart, the targets, the flat curves, and the files the report writes.

Every expectation is computed here independently (closed forms, hand-made trial outcomes),
not copied from the code under test.
"""

import json
import math
from pathlib import Path
from statistics import NormalDist

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from matplotlib.collections import PathCollection

from mcexp import plots, report
from mcexp.notebook import by_method
from mcexp.report import PAPER_TABLE1, collect, mcnemar, table1, table1_views, wilson

Z = NormalDist().inv_cdf(0.975)
TRIALS = 20


def wilson_closed_form(k, n, z=Z):
    p = k / n
    centre = p + z * z / (2 * n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return (centre - half) / (1 + z * z / n), (centre + half) / (1 + z * z / n)


def mcnemar_closed_form(b, c):
    """Two-sided exact binomial test of b successes in b + c at 1/2, by direct summation."""
    n = b + c
    if n == 0:
        return 1.0
    tail = sum(math.comb(n, i) for i in range(min(b, c) + 1)) / 2**n
    return 1.0 if b == c else min(1.0, 2 * tail)


def outcomes(k, n=TRIALS, first=0):
    """``n`` booleans with ``k`` successes starting at trial ``first`` (cyclically)."""
    ok = np.zeros(n, dtype=bool)
    ok[(first + np.arange(k)) % n] = True
    return ok


def write_job(
    root,
    sweep,
    *,
    task="pih",
    ratio=0.385,
    method="base",
    seed=0,
    success,
    frame="target",
    study="table1",
    flat=False,
    shuffle=None,
    name=None,
    drop=(),
    dx_shift=0.0,
):
    """A finished job folder as ``mcexp.job`` writes it (the files the report reads)."""
    name = name or f"frame={frame},method={method},seed={seed},task.chamfer_ratio={ratio}"
    job = Path(root) / sweep / name
    job.mkdir(parents=True)
    success = np.asarray(success, dtype=bool)
    trials = pd.DataFrame(
        {
            "trial": np.arange(len(success)),
            "success": success,
            "reason": np.where(success, "inserted", "jammed"),
            "dx_mm": np.linspace(-0.5, 0.5, len(success)) + dx_shift,
            "dy_mm": 0.0,
            "dtheta_deg": np.linspace(-5, 5, len(success)),
        }
    )
    if shuffle is not None:
        trials = trials.iloc[shuffle].reset_index(drop=True)
    trials.to_csv(job / "trials.csv", index=False)
    start, end = 10.0, 9.8 if flat else 4.0
    updates = np.arange(1, 6)
    best = np.linspace(start, end, len(updates))
    curve = {
        "update": updates,
        "mean_total": best + 0.5 * (updates > 1),
        "best_sample": best,
        "best_total": best,
    }
    for comp in ("terminal", "friction", "squeeze", "stability", "regularisation"):
        curve[f"mean_{comp}"] = best / 5
    curve["sigma"] = 0.1
    pd.DataFrame(curve).to_csv(job / "curve.csv", index=False)
    (job / "config.yaml").write_text(
        "cost:\n  alpha: [1.0, 1.0, 1.0, 1.0, 1.0]\nuncertainty:\n  name: camera\n"
    )
    metrics = {
        "study": study,
        "task": task,
        "method": method,
        "chamfer_ratio": ratio,
        "mu": 0.6,
        "seed": seed,
        "eval_seed": 2024,
        "success": int(success.sum()),
        "trials": len(success),
        "frame": frame,
        "start_cost": start,
        "best_cost": end,
        "final_cost": {"total": end, "terminal": end / 2},
        "improvement": (start - end) / start,
        "flat_curve": flat,
        "wall_s": 60.0,
        "finished_at": 1_000_000.0 + 100 * seed,
        "reasons": {"inserted": int(success.sum())},
    }
    if frame is None:
        del metrics["frame"]
    for key in drop:
        del metrics[key]
    (job / "metrics.json").write_text(json.dumps(metrics))
    return job


# Per seed of pih 0.385: base and robust outcomes with known discordant pairs.
# seed 0: base trials 0-9 succeed, robust 0-17: b = 8, c = 0
# seed 1: base 0-11, robust 2-19 (18 successes): b = 8 (12..19), c = 2 (0, 1)
# seed 2: base 0-4, robust 0-15: b = 11, c = 0
CELL = {
    0: (outcomes(10), outcomes(18)),
    1: (outcomes(12), outcomes(18, first=2)),
    2: (outcomes(5), outcomes(16)),
}
CELL_B = sum(int((r & ~b).sum()) for b, r in CELL.values())
CELL_C = sum(int((b & ~r).sum()) for b, r in CELL.values())


def write_cell(root, sweep="pih", shuffle_seed1=None, **kw):
    for seed, (base, robust) in CELL.items():
        write_job(root, sweep, method="base", seed=seed, success=base, **kw)
        write_job(
            root,
            sweep,
            method="robust",
            seed=seed,
            success=robust,
            shuffle=shuffle_seed1 if seed == 1 else None,
            **kw,
        )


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


def test_table1_pools_seeds_and_pairs_trials_by_index(tmp_path):
    # robust seed 1's trials.csv in reverse row order: positional pairing would be wrong
    reverse = np.arange(TRIALS)[::-1]
    base1, robust1 = CELL[1]
    positional_b = int((robust1[reverse] & ~base1).sum())
    assert positional_b != int((robust1 & ~base1).sum())  # the shuffle does matter
    write_cell(tmp_path, shuffle_seed1=reverse)
    t1 = table1(collect([tmp_path]))
    assert len(t1) == 1
    row = t1.iloc[0]
    assert (row["task"], row["chamfer_ratio"]) == ("pih", 0.385)

    base_counts = [int(b.sum()) for b, _ in CELL.values()]
    robust_counts = [int(r.sum()) for _, r in CELL.values()]
    assert row["base_counts"] == base_counts == [10, 12, 5]
    assert row["robust_counts"] == robust_counts == [18, 18, 16]
    assert row["base_seeds"] == row["robust_seeds"] == [0, 1, 2]
    assert row["base_median"] == 10 and row["base_min"] == 5 and row["base_max"] == 12
    assert row["robust_median"] == 18 and row["robust_min"] == 16 and row["robust_max"] == 18
    assert row["base_n_seeds"] == row["robust_n_seeds"] == row["paired_seeds"] == 3

    k, n = sum(base_counts), 3 * TRIALS
    assert (row["base_k"], row["base_n"], row["base"]) == (k, n, f"{k}/{n}")
    assert row["base_rate"] == pytest.approx(k / n)
    assert (row["base_lo"], row["base_hi"]) == pytest.approx(wilson_closed_form(k, n))
    kr = sum(robust_counts)
    assert (row["robust_lo"], row["robust_hi"]) == pytest.approx(wilson_closed_form(kr, n))

    # discordant pairs summed over seeds, by trial index
    assert (CELL_B, CELL_C) == (8 + 8 + 11, 0 + 2 + 0)
    assert (row["b"], row["c"]) == (CELL_B, CELL_C)
    assert row["paired_trials"] == 3 * TRIALS
    assert row["mcnemar_p"] == pytest.approx(mcnemar_closed_form(CELL_B, CELL_C))
    assert row["paper_base"] == "12/20" and row["paper_robust_k"] == 17


def test_mcnemar_of_one_seed_b8_c1(tmp_path):
    base = outcomes(10)  # trials 0-9
    robust = outcomes(17, first=1)  # trials 1-17: b = 8 (10..17), c = 1 (trial 0)
    write_job(tmp_path, "pih", method="base", success=base)
    write_job(tmp_path, "pih", method="robust", success=robust, shuffle=np.roll(np.arange(20), 7))
    row = table1(collect([tmp_path])).iloc[0]
    assert (row["b"], row["c"]) == (8, 1)
    assert row["mcnemar_p"] == pytest.approx(2 * (math.comb(9, 0) + math.comb(9, 1)) / 2**9)


def test_only_seeds_of_both_methods_are_paired(tmp_path):
    for seed in (0, 1, 2):
        write_job(tmp_path, "pih", method="base", seed=seed, success=CELL[seed][0])
    for seed in (0, 1):
        write_job(tmp_path, "pih", method="robust", seed=seed, success=CELL[seed][1])
    row = table1(collect([tmp_path])).iloc[0]
    assert row["base_n_seeds"] == 3 and row["robust_n_seeds"] == 2 and row["paired_seeds"] == 2
    b = sum(int((CELL[s][1] & ~CELL[s][0]).sum()) for s in (0, 1))
    c = sum(int((CELL[s][0] & ~CELL[s][1]).sum()) for s in (0, 1))
    assert (row["b"], row["c"]) == (b, c)
    assert row["base_k"] == sum(int(CELL[s][0].sum()) for s in (0, 1, 2))
    view, _ = table1_views(table1(collect([tmp_path])))
    assert view.loc[0, "Seeds"] == "base 3, robust 2"


def test_frames_and_studies_stay_out_of_the_headline_table(tmp_path):
    write_cell(tmp_path, "pih")  # frame target
    write_job(tmp_path, "pih_entrance", method="base", success=outcomes(3), frame="entrance")
    write_job(tmp_path, "pih_entrance", method="robust", success=outcomes(4), frame="entrance")
    # an older folder without a frame counts as entrance
    write_job(tmp_path, "old", method="base", seed=1, success=outcomes(7), frame=None)
    write_job(tmp_path, "pih_fixture", method="robust", success=outcomes(1), frame="fixture")
    write_job(tmp_path, "friction", method="robust", success=outcomes(2), study="friction")
    df = collect([tmp_path])
    target = table1(df)
    assert target.loc[0, "base_counts"] == [int(b.sum()) for b, _ in CELL.values()]
    assert target.loc[0, "robust_counts"] == [int(r.sum()) for _, r in CELL.values()]
    entrance = table1(df, frame="entrance")
    assert entrance.loc[0, "base_counts"] == [3, 7] and entrance.loc[0, "base_seeds"] == [0, 1]
    assert entrance.loc[0, "robust_counts"] == [4]
    assert entrance.loc[0, "paired_seeds"] == 1
    fixture = table1(df, frame="fixture").iloc[0]
    assert fixture["robust_counts"] == [1] and fixture["base_n_seeds"] == 0
    assert fixture["paired_seeds"] == 0 and math.isnan(fixture["mcnemar_p"])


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


def test_pairs_on_different_hole_poses_warn(tmp_path):
    write_job(tmp_path, "pih", method="base", success=outcomes(5))
    write_job(tmp_path, "pih", method="robust", success=outcomes(5), dx_shift=0.1)
    with pytest.warns(UserWarning, match="same hole poses"):
        table1(collect([tmp_path]))


def test_rows_follow_the_papers_order(tmp_path):
    for task, ratio in reversed(list(PAPER_TABLE1)):
        for method in ("robust", "base"):
            write_job(tmp_path, task, task=task, ratio=ratio, method=method, success=outcomes(9))
    t1 = table1(collect([tmp_path]))
    assert list(zip(t1["task"], t1["chamfer_ratio"], strict=True)) == list(PAPER_TABLE1)
    assert list(t1["paper_base"]) == [f"{b}/20" for b, _ in PAPER_TABLE1.values()]


def test_views_print_per_seed_pooled_and_paired_cells(tmp_path):
    write_cell(tmp_path)
    view, tex = table1_views(table1(collect([tmp_path])))
    row = view.iloc[0]
    assert row["Base DMP (ours), per seed: median [min–max]"] == "10 [5–12]"
    lo, hi = wilson_closed_form(27, 60)
    assert row["Base DMP (ours), pooled k/n [95% CI]"] == f"27/60 [{lo:.2f}, {hi:.2f}]"
    assert row["Robust DMP (ours), per seed: median [min–max]"] == "18 [16–18]"
    assert row["Robust − base discordant b:c"] == f"{CELL_B}:{CELL_C}"
    assert float(row["McNemar p"]) == pytest.approx(mcnemar_closed_form(CELL_B, CELL_C), rel=0.05)
    assert row["Base DMP (paper)"] == "12/20" and row["Robust DMP (paper)"] == "17/20"
    assert "\\begin{tabular}" in tex and "10 [5--12]" in tex and "27/60" in tex


def targets_text(tmp_path, robust_flat=False, base_flat=False):
    """pih: two rows; robust 18 of 20 on every seed, base as given per row."""
    base_rows = {0.385: [12, 11, 13], 0.256: [8, 9, 7]}
    for ratio, counts in base_rows.items():
        for seed, k in enumerate(counts):
            write_job(
                tmp_path,
                "pih",
                ratio=ratio,
                method="base",
                seed=seed,
                success=outcomes(k),
                flat=base_flat and seed == 2,
            )
            write_job(
                tmp_path,
                "pih",
                ratio=ratio,
                method="robust",
                seed=seed,
                success=outcomes(18),
                flat=robust_flat and seed == 1,
            )
    t1 = table1(collect([tmp_path]))
    return "\n".join(report._targets(t1)), t1


def test_targets_met(tmp_path):
    text, t1 = targets_text(tmp_path)
    assert "- met: robust median over seeds >= 16/20" in text
    assert "- met: robust > base on every row with McNemar p < 0.05" in text
    # robust's successes are a superset of base's on every seed: c = 0
    assert list(t1["c"]) == [0, 0] and list(t1["b"]) == [18 * 3 - 36, 18 * 3 - 24]
    assert "- met: no robust training ended with a flat curve" in text
    assert "declines as the chamfer shrinks within each task: yes" in text
    assert "pih yes (0.385: 0.60 → 0.256: 0.40)" in text


def test_targets_not_met(tmp_path):
    text, _ = targets_text(tmp_path, robust_flat=True, base_flat=True)
    assert "- NOT met: no robust training ended with a flat curve" in text
    assert "method=robust,seed=1,task.chamfer_ratio=0.385" in text
    assert "method=base,seed=2,task.chamfer_ratio=0.256" in text
    assert "base 2" in text and "robust 2" in text


def test_targets_not_met_on_a_tie_or_a_weak_median(tmp_path):
    for seed in range(3):
        write_job(tmp_path, "pih", method="base", seed=seed, success=outcomes(15))
        write_job(tmp_path, "pih", method="robust", seed=seed, success=outcomes(15, first=1))
    text = "\n".join(report._targets(table1(collect([tmp_path]))))
    assert "- NOT met: robust median over seeds >= 16/20" in text
    assert "- NOT met: robust > base on every row" in text
    assert "b:c 3:3, p = 1" in text


def test_flat_jobs_are_listed_whatever_their_study(tmp_path):
    write_job(tmp_path, "pih", method="base", success=outcomes(9), flat=True)
    write_job(tmp_path, "pih", method="robust", success=outcomes(9))
    write_job(
        tmp_path, "stability", method="robust", success=outcomes(9), study="stability", flat=True
    )
    text = "\n".join(report._flat_jobs(collect([tmp_path])))
    assert "2 of 3" in text
    assert "`pih/frame=target,method=base,seed=0,task.chamfer_ratio=0.385`" in text
    assert "`stability/frame=target,method=robust" in text
    assert "`pih/frame=target,method=robust" not in text


def test_learning_curve_shows_best_so_far_and_says_flat():
    curve = pd.DataFrame(
        {
            "update": [1, 2, 3],
            "mean_total": [5.0, 6.0, 4.0],
            "best_total": [5.0, 5.0, 4.0],
            "mean_terminal": [1.0, 1.0, 1.0],
        }
    )
    fig = plots.learning_curve(curve, "pih/job", flat=True)
    ax = fig.axes[0]
    lines = {line.get_label(): line for line in ax.get_lines()}
    assert list(lines["total (best so far)"].get_ydata()) == [5.0, 5.0, 4.0]
    assert list(lines["total (mean policy)"].get_ydata()) == [5.0, 6.0, 4.0]
    assert "FLAT" in ax.get_title()
    plt.close(fig)
    fig = plots.learning_curve(curve, "pih/job")
    assert "FLAT" not in fig.axes[0].get_title()
    plt.close(fig)


def test_seeds_figure_draws_every_seed_and_the_paper(tmp_path):
    write_cell(tmp_path)
    t1 = table1(collect([tmp_path]))
    fig = plots.table1_seeds(t1, "title")
    ax = fig.axes[0]
    points = [c.get_offsets() for c in ax.collections if isinstance(c, PathCollection)]
    ys = sorted(float(y) for pts in points for y in np.asarray(pts)[:, 1])
    expected = sorted([10, 12, 5, 18, 18, 16, 12, 17])  # seeds, then the paper's two stars
    assert ys == expected
    texts = " ".join(t.get_text() for t in ax.texts)
    assert f"b:c = {CELL_B}:{CELL_C}" in texts
    assert ax.get_ylabel() == "successes of 20"
    plt.close(fig)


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
    scattered = {}
    real = plots.success_scatter

    def spy(trials):
        scattered.update(trials)
        return real(trials)

    monkeypatch.setattr(report.plots, "success_scatter", spy)
    out = tmp_path / "report"
    written = report.report([results], out)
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
    assert "55 mm lever" in text and "moves it sideways by nothing" in text
    assert "## Targets" in text and "## Flat training curves" in text
    assert "`mmpih/frame=target,method=robust,seed=0,task.chamfer_ratio=0.192`" in text
    for sweep, jobs in (("pih", 6), ("mmpih", 2), ("pih_entrance", 2)):
        assert f"| {sweep} | {jobs} |" in text
    assert "figures/table1_seeds.png" in text
    # the scatters show seed 0 of the target frame
    assert {"base, seed 0", "robust, seed 0"} <= set(scattered)
    assert list(scattered["base, seed 0"]["success"]) == list(CELL[0][0])
    assert len(list((out / "figures" / "curves").glob("*.png"))) == 10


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


def test_the_times_table_sums_a_probe_grid_and_reads_the_maps_timing(tmp_path):
    from mcexp.report import _stage_times

    grid = tmp_path / "results" / "sensitivity"
    grid.mkdir(parents=True)
    walls = [12.0, 30.0, 48.0]
    pd.DataFrame({"task": ["pih"] * 3, "wall_s": walls}).to_csv(grid / "probe.csv", index=False)
    maps = tmp_path / "maps"
    maps.mkdir()
    (maps / "timing.json").write_text(json.dumps({"stage": "maps", "jobs": 7, "wall_s": 150.0}))
    rows = _stage_times([tmp_path / "results"], maps)
    assert rows == [
        f"| sensitivity probe grid | 3 cells | {sum(walls) / 60:.1f} | – |",
        "| maps | 7 | 2.5 | – |",
    ]
    assert _stage_times([tmp_path / "results"], None) == rows[:1]
