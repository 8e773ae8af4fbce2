"""The report's figures (:mod:`mcexp.analysis.report.figures`, :mod:`mcexp.analysis.plots`):
what each draws, checked against hand-made inputs.

Every expectation is computed here independently (closed forms, hand-made trial outcomes),
not copied from the code under test.
"""

import math

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from matplotlib.collections import PathCollection
from report_helpers import (
    CELL_B,
    CELL_C,
    LABELS,
    expected_change,
    gap_rows,
    write_cell,
    write_proxy_jobs,
)

from mcexp.analysis.plots import mechanics, reality_gap, sensitivity, success, training
from mcexp.analysis.report.collect import collect
from mcexp.analysis.report.tables import PAPER_TABLE1, table1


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
