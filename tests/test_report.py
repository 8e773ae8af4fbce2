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
from scipy.stats import binomtest

from mcexp.analysis import report
from mcexp.analysis.plots import mechanics, reality_gap, sensitivity, success, training
from mcexp.analysis.report import (
    PAPER_REAL,
    PAPER_TABLE1,
    collect,
    friction_proxy_table,
    friction_proxy_view,
    gap_table,
    mcnemar,
    proxy_table,
    proxy_views,
    table1,
    table1_views,
    wilson,
)
from mcexp.notebook import by_method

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
    mu=0.6,
    eval_mu=None,
    extra=None,
):
    """A finished job folder as ``mcexp.experiment.job`` writes it (the files the report reads)."""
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
        "mu": mu,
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
    if eval_mu is not None:
        metrics["eval_mu"] = eval_mu
    metrics.update(extra or {})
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
    fig = training.learning_curve(curve, "pih/job", flat=True)
    ax = fig.axes[0]
    lines = {line.get_label(): line for line in ax.get_lines()}
    assert list(lines["total (best so far)"].get_ydata()) == [5.0, 5.0, 4.0]
    assert list(lines["total (mean policy)"].get_ydata()) == [5.0, 6.0, 4.0]
    assert "FLAT" in ax.get_title()
    plt.close(fig)
    fig = training.learning_curve(curve, "pih/job")
    assert "FLAT" not in fig.axes[0].get_title()
    plt.close(fig)


def test_seeds_figure_draws_every_seed_and_the_paper(tmp_path):
    write_cell(tmp_path)
    t1 = table1(collect([tmp_path]))
    fig = success.table1_seeds(t1, "title")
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
    scattered, papers = {}, {}
    real = success.success_scatter

    def spy(trials, what, paper):
        scattered.update(trials)
        papers[what] = paper
        return real(trials, what, paper)

    monkeypatch.setattr(success, "success_scatter", spy)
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
    from mcexp.analysis.report import _stage_times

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


# ---------------------------------------------------------------------------------------------
# The proxy world: Table I, the friction cross-test and the gap sensitivity
# (mcexp.studies.transfer's trials_proxy.csv and gaps.csv, made here by hand).

PHYSICS = ("pad1_mu_factor", "kc1_factor", "mass_factor", "grasp_offset_mm", "latency_steps")

# Proxy outcomes per Table I row, seed and method (robust_dr only on pih 0.128).
PROXY = {
    ("pih", 0.128): {
        0: {"base": outcomes(4), "robust": outcomes(15), "robust_dr": outcomes(17)},
        1: {
            "base": outcomes(6, first=3),
            "robust": outcomes(14),
            "robust_dr": outcomes(13, first=2),
        },
        2: {"base": outcomes(2), "robust": outcomes(16, first=4), "robust_dr": outcomes(18)},
    },
    ("pih", 0.385): {
        0: {"base": outcomes(9), "robust": outcomes(19)},
        1: {"base": outcomes(8, first=12), "robust": outcomes(18)},
        2: {"base": outcomes(10), "robust": outcomes(20)},
    },
}
SIM = {  # successes in sim per row, method and seed
    ("pih", 0.128): {"base": (5, 7, 3), "robust": (17, 18, 16), "robust_dr": (18, 18, 19)},
    ("pih", 0.385): {"base": (11, 12, 10), "robust": (20, 19, 20)},
}
COST = {"robust": (100.0, 1000), "robust_dr": (300.0, 3000)}  # wall_s and rollouts per seed + 1


def write_proxy_jobs(root, with_dr=True):
    """Sim job folders of :data:`SIM` (robust_dr in its own sweep, with distinct costs)."""
    for (task, ratio), methods in SIM.items():
        for method, counts in methods.items():
            if method == "robust_dr" and not with_dr:
                continue
            for seed, k in enumerate(counts):
                extra = {}
                if method in COST:
                    wall, rollouts = COST[method]
                    extra = {
                        "wall_s": wall * (seed + 1),
                        "rollouts_simulated": rollouts * (seed + 1),
                    }
                write_job(
                    root,
                    "pih_dr" if method == "robust_dr" else task,
                    task=task,
                    ratio=ratio,
                    method=method,
                    seed=seed,
                    success=outcomes(k),
                    extra=extra,
                )


def proxy_trials(df, outcome, *, reverse=None, physics_shift=None):
    """``trials_proxy.csv`` for the jobs of ``df``: ``outcome(job)`` → the proxy successes
    (None: no proxy trials); poses and physics per seed, alike for every method of a seed.
    ``reverse``: (sweep, job) whose rows are written in reverse; ``physics_shift``: (sweep,
    job) whose physics differs."""
    frames = []
    for _, job in df.iterrows():
        ok = outcome(job)
        if ok is None:
            continue
        rng = np.random.default_rng(int(job["seed"]))
        n = len(ok)
        t = pd.DataFrame(
            {
                "sweep": job["sweep"],
                "job": job["job"],
                "study": job["study"],
                "task": job["task"],
                "chamfer_ratio": job["chamfer_ratio"],
                "method": job["method"],
                "seed": job["seed"],
                "mu": job["mu"],
                "eval_mu": job["eval_mu"],
                "frame": job["frame"],
                "trial": np.arange(n),
                "dx_mm": np.linspace(-0.5, 0.5, n) + 0.3,
                "dy_mm": 0.0,
                "dtheta_deg": np.linspace(-5, 5, n),
                "success": ok,
                "reason": np.where(ok, "success", "jammed"),
                **{c: rng.uniform(0.8, 1.2, n) for c in PHYSICS},
            }
        )
        key = (job["sweep"], job["job"])
        if physics_shift == key:
            t["kc1_factor"] += 0.05
        if reverse == key:
            t = t.iloc[::-1]
        frames.append(t)
    return pd.concat(frames, ignore_index=True)


def proxy_outcome(job):
    return PROXY[(job["task"], job["chamfer_ratio"])][int(job["seed"])].get(job["method"])


def expected_pairs(row, first, second):
    """Discordant proxy pairs pooled over seeds, second against first, by trial index."""
    seeds = PROXY[row]
    b = sum(int((s[second] & ~s[first]).sum()) for s in seeds.values())
    c = sum(int((s[first] & ~s[second]).sum()) for s in seeds.values())
    return b, c


def test_proxy_table_pools_proxy_trials_and_pairs_them_on_seed_and_trial(tmp_path):
    write_proxy_jobs(tmp_path)
    df = collect([tmp_path])
    seed1_dr = df[(df["method"] == "robust_dr") & (df["seed"] == 1)].iloc[0]
    # robust_dr seed 1's proxy rows in reverse order: positional pairing would be wrong
    reverse = (seed1_dr["sweep"], seed1_dr["job"])
    robust1, dr1 = PROXY[("pih", 0.128)][1]["robust"], PROXY[("pih", 0.128)][1]["robust_dr"]
    assert int((dr1[::-1] & ~robust1).sum()) != int((dr1 & ~robust1).sum())
    pt = proxy_table(df, proxy_trials(df, proxy_outcome, reverse=reverse))
    assert list(zip(pt["task"], pt["chamfer_ratio"], strict=True)) == [
        ("pih", 0.385),
        ("pih", 0.128),
    ]  # the paper's order
    row = pt.iloc[1]
    cell = PROXY[("pih", 0.128)]
    for method in ("base", "robust", "robust_dr"):
        counts = [int(cell[s][method].sum()) for s in (0, 1, 2)]
        k, n = sum(counts), 3 * TRIALS
        assert row[f"{method}_proxy_counts"] == counts
        assert row[f"{method}_proxy_seeds"] == [0, 1, 2]
        assert (row[f"{method}_proxy_k"], row[f"{method}_proxy_n"]) == (k, n)
        assert (row[f"{method}_proxy_lo"], row[f"{method}_proxy_hi"]) == pytest.approx(
            wilson_closed_form(k, n)
        )
        sim = SIM[("pih", 0.128)][method]
        assert (row[f"{method}_sim_k"], row[f"{method}_sim_n"]) == (sum(sim), n)
        assert row[f"{method}_sim_counts"] == list(sim)
    assert row["base_proxy_counts"] == [4, 6, 2] and row["robust_dr_proxy_k"] == 48
    b, c = expected_pairs(("pih", 0.128), "base", "robust")
    assert (row["b"], row["c"], row["paired_seeds"], row["paired_trials"]) == (b, c, 3, 60)
    assert row["p"] == pytest.approx(binomtest(b, b + c, 0.5).pvalue)
    assert row["p"] == pytest.approx(mcnemar_closed_form(b, c))
    db, dc = expected_pairs(("pih", 0.128), "robust", "robust_dr")
    # seed 0: robust 0-14, robust_dr 0-16; seed 1: 0-13, 2-14; seed 2: 4-19, 0-17
    assert (db, dc) == (2 + 1 + 4, 0 + 2 + 2)
    assert (row["dr_b"], row["dr_c"], row["dr_paired_seeds"]) == (db, dc, 3)
    assert row["dr_p"] == pytest.approx(mcnemar_closed_form(db, dc))
    # the cost of domain randomisation: mean over seeds of wall_s and rollouts
    assert row["robust_wall_s_mean"] == pytest.approx(200.0)
    assert row["robust_rollouts_mean"] == pytest.approx(2000.0)
    assert row["robust_dr_wall_s_mean"] == pytest.approx(600.0)
    assert row["robust_dr_rollouts_mean"] == pytest.approx(6000.0)
    assert (row["paper_real_base"], row["paper_real_robust"]) == ("2/20", "18/20")
    assert PAPER_REAL[("pih", 0.128)] == (2, 18)
    # pih 0.385 has no robust_dr and no real-world number
    other = pt.iloc[0]
    assert other["robust_dr_n_seeds"] == 0 and other["robust_dr_proxy_counts"] == []
    for col in ("robust_dr_proxy_k", "robust_dr_proxy_lo", "dr_b", "dr_c", "dr_p"):
        assert math.isnan(other[col]), col
    assert other["paper_real_base"] == "–" and math.isnan(other["paper_real_robust_k"])
    b, c = expected_pairs(("pih", 0.385), "base", "robust")
    assert (other["b"], other["c"]) == (b, c) == (10 + 12 + 10, 0 + 2 + 0)
    view, tex = proxy_views(pt)
    lo, hi = wilson_closed_form(48, 60)
    assert (
        view.loc[1, "Robust DMP + DR, proxy pooled k/n [95% CI]"] == f"48/60 [{lo:.2f}, {hi:.2f}]"
    )
    assert view.loc[1, "Robust DMP + DR, proxy per seed"] == "17, 13, 18"
    assert view.loc[1, "Proxy: robust_dr − robust b:c"] == f"{db}:{dc}"
    assert view.loc[1, "Robust + DR training: wall / rollouts (mean)"] == "600 s / 6000"
    assert view.loc[0, "Robust DMP + DR, proxy pooled k/n [95% CI]"] == "–"
    assert view.loc[0, "Proxy: McNemar p (DR)"] == "–"
    assert view.loc[0, "Base DMP (paper, real)"] == "–"
    assert "\\begin{tabular}" in tex and "48/60" in tex and " -- " in tex


def test_proxy_targets_met_not_met_and_not_measured(tmp_path):
    write_proxy_jobs(tmp_path)
    df = collect([tmp_path])
    text = "\n".join(report._proxy_targets(proxy_table(df, proxy_trials(df, proxy_outcome))))
    assert "- met: (a) robust > base in the proxy on every row" in text
    assert "- met: (a) the same on the rows the paper tested on hardware (pih 0.128 robust" in text
    # robust_dr 48/60 >= robust 45/60 on pih 0.128, absent on pih 0.385
    assert "- not measured: (b) robust_dr >= robust" in text
    assert "pih 0.385 not measured" in text and "pih 0.128 robust_dr 48/60 vs robust 45/60" in text
    assert "base 48/120 → 39/120" in text  # sim (5+7+3 + 11+12+10) → proxy (12 + 27)
    assert "robust 110/120 → 102/120" in text and "robust_dr 55/60 → 48/60" in text
    assert "took 600 s and 6000 rollouts on average against robust's 200 s and 2000" in text
    assert "(× 3 the time, × 3 the rollouts; rows with both: pih 0.128)" in text

    # robust_dr worse than robust on its row; base as good as robust on pih 0.385
    def worse(job):
        ok = proxy_outcome(job)
        if ok is None:
            return None
        if job["method"] == "robust_dr":
            return outcomes(5)
        if job["chamfer_ratio"] == 0.385 and job["method"] == "base":
            return PROXY[("pih", 0.385)][int(job["seed"])]["robust"]
        return ok

    text = "\n".join(report._proxy_targets(proxy_table(df, proxy_trials(df, worse))))
    assert "- NOT met: (a) robust > base in the proxy on every row" in text
    assert "pih 0.385 robust 57/60 vs base 57/60, b:c 0:0, p = 1" in text
    assert "- met: (a) the same on the rows the paper tested on hardware" in text
    assert "- NOT met: (b) robust_dr >= robust" in text


def test_proxy_table_without_robust_dr(tmp_path):
    write_proxy_jobs(tmp_path, with_dr=False)
    df = collect([tmp_path])
    pt = proxy_table(df, proxy_trials(df, proxy_outcome))
    assert len(pt) == 2
    assert (pt["robust_dr_n_seeds"] == 0).all()
    assert pt["robust_dr_proxy_k"].isna().all() and pt["dr_p"].isna().all()
    assert pt["robust_dr_wall_s_mean"].isna().all()
    assert list(pt["base_proxy_k"]) == [27, 12]
    view, _ = proxy_views(pt)
    assert set(view["Robust DMP + DR, sim pooled k/n"]) == {"–"}
    text = "\n".join(report._proxy_targets(pt))
    assert "- not measured: (b) robust_dr >= robust" in text
    assert "not measured (no robust_dr jobs)" in text
    assert "robust_dr not measured" in text


def test_proxy_table_warns_on_missing_trials_and_different_physics(tmp_path):
    write_proxy_jobs(tmp_path)
    df = collect([tmp_path])
    dr0 = df[(df["method"] == "robust_dr") & (df["seed"] == 0)].iloc[0]
    trials = proxy_trials(df, proxy_outcome, physics_shift=(dr0["sweep"], dr0["job"]))
    with pytest.warns(UserWarning, match="robust and robust_dr were not tested on the same proxy"):
        proxy_table(df, trials)

    # seed 2 of base without proxy trials: pooled over seeds 0, 1; paired on those
    def no_base2(job):
        return None if (job["method"], job["seed"]) == ("base", 2) else proxy_outcome(job)

    with pytest.warns(UserWarning, match="no proxy trials for 2 job"):
        pt = proxy_table(df, proxy_trials(df, no_base2))
    row = pt.iloc[1]
    assert row["base_proxy_seeds"] == [0, 1] and row["base_proxy_k"] == 10
    assert row["base_proxy_n"] == 40 and row["paired_seeds"] == 2
    cell = PROXY[("pih", 0.128)]
    b = sum(int((cell[s]["robust"] & ~cell[s]["base"]).sum()) for s in (0, 1))
    assert row["b"] == b


FRICTION = {  # (trained μ, world μ) → successes in sim, in the proxy
    (0.05, 0.05): (9, 7),
    (0.05, 0.6): (12, 10),
    (0.6, 0.05): (3, 1),
    (0.6, 0.6): (15, 14),
}


def write_friction(root):
    for (mu, world), (k, _) in FRICTION.items():
        write_job(
            root,
            "friction",
            study="friction",
            method="base",
            mu=mu,
            eval_mu=world,
            success=outcomes(k),
            name=f"eval.mu={world},method=base,seed=0,task.mu={mu}",
        )


def friction_outcome(job):
    if job["study"] != "friction":
        return proxy_outcome(job)
    return outcomes(FRICTION[(job["mu"], job["eval_mu"])][1])


def test_friction_proxy_table_puts_sim_beside_proxy(tmp_path):
    write_friction(tmp_path)
    df = collect([tmp_path])
    table = friction_proxy_table(df, proxy_trials(df, friction_outcome))
    got = {
        (r["mu"], r["eval_mu"]): (r["sim_k"], r["proxy_k"], r["sim_n"], r["proxy_n"])
        for _, r in table.iterrows()
    }
    assert got == {key: (s, p, TRIALS, TRIALS) for key, (s, p) in FRICTION.items()}
    view = friction_proxy_view(table).set_index("policy")
    assert view.loc["DMP_0.05", "world mu=0.05 (sim / proxy)"] == "9 / 7"
    assert view.loc["DMP_0.6", "world mu=0.6 (sim / proxy)"] == "15 / 14"
    # without proxy trials the proxy side says so
    empty = pd.DataFrame(columns=["sweep", "job", "trial", "success"])
    none = friction_proxy_view(friction_proxy_table(df, empty))
    assert none.set_index("policy").loc["DMP_0.6", "world mu=0.05 (sim / proxy)"] == "3 / –"


GAP_LEVELS = [("kc", "low", -0.2), ("kc", "high", 0.2), ("latency", "high", 0.02)] + [
    ("camera_bias_xy", "low", -5e-4),
    ("camera_bias_xy", "high", 5e-4),
]


def gap_rows(df):
    """``gaps.csv`` rows for the Table I jobs of ``df``: success = sim_success + a known
    offset per method, level and seed (clipped to [0, 20])."""
    rows = []
    for _, job in df[df["study"] == "table1"].iterrows():
        sim = int(job["success"])
        for i, (key, level, value) in enumerate(GAP_LEVELS):
            rows.append(
                {
                    "sweep": job["sweep"],
                    "job": job["job"],
                    "study": "table1",
                    "task": job["task"],
                    "chamfer_ratio": job["chamfer_ratio"],
                    "method": job["method"],
                    "seed": job["seed"],
                    "frame": job["frame"],
                    "key": key,
                    "level": level,
                    "value": value,
                    "success": int(np.clip(sim + gap_offset(job["method"], i, job["seed"]), 0, 20)),
                    "trials": TRIALS,
                    "sim_success": sim,
                }
            )
    return pd.DataFrame(rows)


def gap_offset(method, i, seed):
    return {"base": [-3, 1, -2, 0, -1], "robust": [0, 0, -4, 1, 0]}.get(method, [1] * 5)[i] - (
        seed == 2 and i == 0
    )


def expected_change(df, method, ratio, i):
    jobs = df[(df["method"] == method) & (df["chamfer_ratio"] == ratio)]
    total = 0
    for _, job in jobs.iterrows():
        sim = int(job["success"])
        total += int(np.clip(sim + gap_offset(method, i, job["seed"]), 0, 20)) - sim
    return total


LABELS = [
    "k_c −20 %",
    "k_c +20 %",
    "latency 20 ms",
    "camera bias x −0.5 mm",
    "camera bias x +0.5 mm",
]


def test_gap_table_pools_the_change_over_seeds(tmp_path):
    write_proxy_jobs(tmp_path)
    df = collect([tmp_path])
    table = gap_table(gap_rows(df))
    assert list(table["policy"]) == [
        "pih 0.385 base",
        "pih 0.385 robust",
        "pih 0.128 base",
        "pih 0.128 robust",
        "pih 0.128 robust_dr",
    ]
    assert [c for c in table.columns if c not in report.GAP_KEYS] == LABELS
    for _, row in table.iterrows():
        assert row["seeds"] == 3 and row["trials"] == 3 * TRIALS
        sim = sum(SIM[(row["task"], row["chamfer_ratio"])][row["method"]])
        assert row["sim"] == f"{sim}/60"
        for i, label in enumerate(LABELS):
            assert row[label] == expected_change(df, row["method"], row["chamfer_ratio"], i)
    # robust pih 0.385 is at 20/20 twice: +1 is clipped there, so camera bias x −0.5 mm adds 1
    assert table.set_index("policy").loc["pih 0.385 robust", "camera bias x −0.5 mm"] == 1
    # base pih 0.128 (5, 7, 3 in sim): −3, −3 and −4 clipped at zero to −3
    assert table.set_index("policy").loc["pih 0.128 base", "k_c −20 %"] == -9
    worst = report._gap_worst(gap_rows(df))
    assert worst[2] == "- pih 0.128 base (sim 15/60, 3 seeds): k_c −20 %: −9; latency 20 ms: −6"
    assert worst[1] == "- pih 0.385 robust (sim 59/60, 3 seeds): latency 20 ms: −12; k_c −20 %: −1"
    assert (
        worst[4]
        == "- pih 0.128 robust_dr (sim 55/60, 3 seeds): no single range lowers its successes"
    )


def test_gap_labels_carry_units():
    assert reality_gap.gap_label("kc", -0.2) == "k_c −20 %"
    assert reality_gap.gap_label("pad_mu", 0.3) == "pad μ +30 %"
    assert reality_gap.gap_label("latency", 0.02) == "latency 20 ms"
    assert reality_gap.gap_label("camera_bias_xy", 5e-4) == "camera bias x +0.5 mm"
    assert reality_gap.gap_label("camera_bias_theta_deg", -1.0) == "camera bias θ −1°"
    assert reality_gap.gap_label("grasp_offset", -1e-3) == "grasp offset −1 mm"
    assert reality_gap.gap_label("setpoint_noise", 1e-4) == "set-point noise σ 0.1 mm"
    assert reality_gap.gap_label("kc", math.nan, "low") == "k_c low"


def test_gap_bars_draws_one_bar_per_range_and_level(tmp_path):
    write_proxy_jobs(tmp_path)
    df = collect([tmp_path])
    gaps = gap_rows(df)
    # the friction cross-test's pih 0.385 base policies stay out of Table I's panels
    friction = gaps[(gaps["chamfer_ratio"] == 0.385) & (gaps["method"] == "base")].assign(
        study="friction", success=0
    )
    path = tmp_path / "gaps.png"
    fig = reality_gap.gap_bars(pd.concat([gaps, friction]), path, rows=list(PAPER_TABLE1))
    assert path.stat().st_size > 20_000
    axes = np.asarray(fig.axes).reshape(2, 3)  # rows pih 0.385, pih 0.128; three methods
    assert axes[0, 0].get_title().startswith("pih 0.385 base: sim 33/60")
    assert axes[0, 2].get_title() == "pih 0.385 robust_dr: not measured"
    ax = axes[1, 0]
    assert ax.get_title() == "pih 0.128 base: sim 15/60 (3 seeds)"
    assert [t.get_text() for t in ax.get_yticklabels()] == LABELS
    widths = [p.get_width() for p in ax.patches]
    assert widths == [expected_change(df, "base", 0.128, i) for i in range(len(LABELS))]
    widths = [p.get_width() for p in axes[0, 0].patches]
    assert widths == [expected_change(df, "base", 0.385, i) for i in range(len(LABELS))]
    assert fig.get_supxlabel() == "change in successes vs sim (of 60 trials)"
    assert "one at a time" in fig.get_suptitle()
    assert ax.get_xlim()[0] < 0 < ax.get_xlim()[1]
    plt.close(fig)
    # the paper's real-world count beside the rows and methods that have one
    fig = reality_gap.gap_bars(gaps, rows=list(PAPER_TABLE1), real={("pih", 0.128): (2, 18)})
    axes = np.asarray(fig.axes).reshape(2, 3)
    assert axes[1, 0].get_title().endswith("\nthe paper's real world: 2/20")
    assert axes[1, 1].get_title().endswith("\nthe paper's real world: 18/20")
    assert "real world" not in axes[0, 0].get_title() + axes[1, 2].get_title()
    plt.close(fig)


def write_transfer(folder, df, trials_outcome=proxy_outcome):
    folder.mkdir(parents=True)
    proxy_trials(df, trials_outcome).to_csv(folder / "trials_proxy.csv", index=False)
    gap_rows(df).to_csv(folder / "gaps.csv", index=False)
    world = {"name": "proxy", "pad_mu": 0.3, "kc": 0.2, "latency": 0.02, "camera_bias_xy": 5e-4}
    (folder / "transfer.json").write_text(json.dumps({"world": world, "jobs": len(df)}))


def test_report_cli_with_transfer_writes_the_proxy_sections(tmp_path, monkeypatch, capsys):
    results = tmp_path / "results"
    write_proxy_jobs(results)
    write_friction(results)
    df = collect([results])
    write_transfer(tmp_path / "transfer", df, friction_outcome)
    monkeypatch.setattr(report, "_policy_figures", lambda *a, **k: [])  # no MuJoCo here
    out = tmp_path / "report"
    report.main([str(results), "--transfer", str(tmp_path / "transfer"), "--out", str(out)])
    assert "proxy_rows: 2" in capsys.readouterr().out
    text = (out / "report.md").read_text()
    assert "## Table I in the proxy world" in text
    assert "pad friction ±30 %, each arm's impedance stiffness k_c ±20 %" in text
    assert "set points 0–20 ms late), and a camera bias within ±0.5 mm" in text
    assert "- met: (a) robust > base in the proxy on every row" in text
    assert "- not measured: (b) robust_dr >= robust" in text
    assert "### Friction cross-test in the proxy world" in text
    assert "| DMP_0.05 | 9 / 7 | 12 / 10 |" in text and "of 20 trials per cell" in text
    assert text.index("## Friction study") < text.index("### Friction cross-test in the proxy")
    assert "## Gap sensitivity: one proxy range at a time" in text
    assert "- pih 0.128 base (sim 15/60, 3 seeds): k_c −20 %: −9; latency 20 ms: −6" in text
    assert "- `gaps.png`" in text
    saved = pd.read_csv(out / "table1_proxy.csv")
    assert list(saved["robust_proxy_k"]) == [57, 45]
    assert list(saved["b"]) == [
        expected_pairs(("pih", 0.385), "base", "robust")[0],
        expected_pairs(("pih", 0.128), "base", "robust")[0],
    ]
    assert "48/60" in (out / "table1_proxy.md").read_text()
    assert (out / "table1_proxy.tex").read_text().startswith("\\begin{tabular}")
    assert (out / "gaps.png").stat().st_size > 20_000
    gaps = pd.read_csv(out / "gaps.csv")
    assert len(gaps) == 5 and "friction" not in " ".join(gaps["policy"])
    assert "| pih 0.128 base | 3 | 60 | 15/60 | −9 |" in (out / "gaps.md").read_text()
    friction = pd.read_csv(out / "friction_proxy.csv")
    assert sorted(friction["proxy_k"]) == sorted(p for _, p in FRICTION.values())


def test_report_cli_transfer_folder_without_trials_fails_in_one_line(tmp_path, capsys):
    write_proxy_jobs(tmp_path / "results")
    (tmp_path / "empty").mkdir()
    with pytest.raises(SystemExit) as err:
        report.main([str(tmp_path / "results"), "--transfer", str(tmp_path / "empty")])
    assert err.value.code == 2
    message = capsys.readouterr().err
    assert "no trials_proxy.csv in" in message and message.count("\n") == 1


def test_the_worst_ranges_keep_ties():
    keys = [("kc", "low", -0.2), ("kc", "high", 0.2), ("latency", "high", 0.02)]
    keys += [("mass", "low", -0.2)]
    changes = [-3, -1, -3, -3]  # three ranges tie for the worst
    gaps = pd.DataFrame(
        {
            "task": "pih",
            "chamfer_ratio": 0.128,
            "method": "robust",
            "seed": 0,
            "key": [k for k, _, _ in keys],
            "level": [lv for _, lv, _ in keys],
            "value": [v for _, _, v in keys],
            "success": [17 + c for c in changes],
            "trials": TRIALS,
            "sim_success": 17,
        }
    )
    assert report._gap_worst(gaps) == [
        "- pih 0.128 robust (sim 17/20, 1 seed): k_c −20 %: −3; latency 20 ms: −3; mass −20 %: −3"
    ]


def test_crossing_is_the_least_separation_of_the_controls_along_the_grasp_axis():
    # pads on the x axis 40 mm apart; u1 starts 10 mm left of u2 and ends 5 mm right of it
    n = 4
    pivots = np.zeros((n, 2, 2))
    pivots[:, 0, 0], pivots[:, 1, 0] = -0.02, 0.02
    u = np.zeros((n, 2, 2))
    u[:, 0, 0] = [-0.005, -0.002, 0.001, 0.0025]
    u[:, 1, 0] = [0.005, 0.002, -0.001, -0.0025]
    u[:, :, 1] = 0.3  # a shift along the other axis changes nothing
    # (u1 - u2)·(c1 - c2)/|c1 - c2| = -(u1x - u2x): +10, +4, -2, -5 mm
    assert mechanics.crossing_mm(u, pivots) == pytest.approx(-5.0)
    assert mechanics.crossing_mm(u[:2], pivots[:2]) == pytest.approx(4.0)
    fig = mechanics.trajectories(
        {"a": {"u": u, "z": np.zeros((n, 3)), "pivots": pivots}}, paper="the paper: x"
    )
    ax = fig.axes[0]
    assert ax.get_title().startswith("a: controls cross") and "−5 mm" in ax.get_title()
    assert "the paper: x" in fig._suptitle.get_text()
    plt.close(fig)


def test_squeeze_forces_name_each_pad_with_its_mean_force():
    t = np.linspace(0, 1, 5)
    force = np.stack([np.full(5, 2.0), np.arange(5.0)], axis=1)  # means 2 and 2
    force[:, 1] *= 3  # means 2 and 6
    fig = mechanics.squeeze_forces({"DMP": (t, force)}, paper="paper says")
    labels = [line.get_label() for line in fig.axes[0].get_lines()]
    assert labels == ["DMP, pad 1 (mean 2 N)", "DMP, pad 2 (mean 6 N)"]
    assert fig.axes[0].get_title().endswith("paper says")
    plt.close(fig)


def test_learning_curves_give_each_term_one_colour_whichever_terms_are_drawn():
    one = pd.DataFrame({"update": [1, 2], "mean_total": [2.0, 1.0], "mean_squeeze": [1.0, 1.0]})
    two = one.assign(mean_terminal=[0.5, 0.5])
    colours = []
    for curve in (one, two):
        fig = training.learning_curve(curve, "x")
        lines = {line.get_label(): line.get_color() for line in fig.axes[0].get_lines()}
        colours.append(lines["squeeze"])
        assert fig.axes[0].get_title() == "Learning curve: x"
        plt.close(fig)
    assert colours[0] == colours[1]


def test_a_sensitivity_panel_carries_the_papers_number_for_its_row():
    df = pd.DataFrame(
        {
            "chamfer_ratio": [0.385, 0.128],
            "successes": [3, 1],
            "trials": [4, 4],
            "sigma_theta_scale": [1.0, 1.0],
            "lever_mm": [55.0, 55.0],
            "frame": ["target", "target"],
        }
    )
    from mcexp.studies.sensitivity import paper_base

    fig = sensitivity.sensitivity_heatmap(df, paper=paper_base("pih"))
    titles = [ax.get_title() for ax in fig.axes[:2]]
    base = {r: k[0] for (t, r), k in PAPER_TABLE1.items() if t == "pih"}
    assert titles == [
        f"chamfer ratio 0.385\npaper's base DMP: {base[0.385]}/20\n(σ ×1, target frame)",
        f"chamfer ratio 0.128\npaper's base DMP: {base[0.128]}/20\n(σ ×1, target frame)",
    ]
    plt.close(fig)


def test_the_papers_count_is_looked_up_by_row_and_method():
    from mcexp.core.paper import TABLE1_REAL, successes

    base, robust = PAPER_TABLE1[("pih", 0.128)]
    # a ratio read back from a CSV is matched to the row it rounds to
    assert successes("pih", 0.12800000001, "base") == base
    assert successes("pih", 0.128, "robust") == robust
    assert successes("pih", 0.128, "robust", TABLE1_REAL) == TABLE1_REAL[("pih", 0.128)][1]
    assert successes("pih", 0.256, "base", TABLE1_REAL) is None  # no real-world row
    assert successes("pih", 0.128, "robust_dr") is None  # not a method of the paper
