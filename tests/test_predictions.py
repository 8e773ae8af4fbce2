"""The predictions' tests against independent calculations, on hand-made job folders."""

import math
import warnings
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from scipy.stats import norm

from mcexp.analysis import predictions as pred
from mcexp.sim.rollout import Simulator
from mcexp.sim.scene import build_scene
from mcexp.sim.success import entry_tilt
from mcexp.studies.probe import straight_trials


def test_trend_z_squared_is_n_times_the_squared_correlation_of_outcome_and_score():
    k, n, t = [6, 9, 12], [20, 20, 20], [0.128, 0.256, 0.385]
    z, p = pred.trend_test(k, n, t)
    pairs = zip(k, n, strict=True)
    outcome = np.concatenate([np.r_[np.ones(ki), np.zeros(ni - ki)] for ki, ni in pairs])
    score = np.repeat(t, n)
    r = np.corrcoef(outcome, score)[0, 1]
    assert z * z == pytest.approx(len(outcome) * r * r, rel=1e-12)
    assert z > 0 and p == pytest.approx(norm.sf(z))
    assert pred.trend_test([12, 9, 6], n, t)[0] == pytest.approx(-z)
    assert all(math.isnan(v) for v in pred.trend_test([20, 20], [20, 20], [1, 2]))


def _t1(rows):
    cols = ["task", "chamfer_ratio", "base_k", "base_n", "robust_k", "robust_n", "mcnemar_p"]
    return pd.DataFrame(rows, columns=cols)


def test_observations_judge_the_papers_four_claims():
    t1 = _t1(
        [
            ("pih", 0.385, 40, 60, 55, 60, 1e-4),
            ("pih", 0.256, 27, 60, 55, 60, 1e-5),
            ("pih", 0.128, 15, 60, 50, 60, 1e-6),
            ("mmpih", 0.192, 25, 60, 56, 60, 1e-6),
            ("mmpih", 0.128, 14, 60, 48, 60, 1e-6),
        ]
    )
    proxy = pd.DataFrame(
        {
            "base_sim_k": [40, 27],
            "base_proxy_k": [30, 20],
            "robust_sim_k": [55, 55],
            "robust_proxy_k": [55, 54],
            "base_sim_n": [60, 60],
        }
    )
    obs = {o["claim"]: o for o in pred.observations(t1, proxy)}
    assert len(obs) == 4 and all(o["verdict"] == "holds" for o in obs.values())
    # a base drop of 2 trials in 120 is no drop (Fisher's exact, one-sided)
    small = proxy.assign(base_proxy_k=[39, 26])
    third = next(o for o in pred.observations(t1, small) if "proxy" in o["claim"])
    assert third["verdict"] == "does NOT hold" and third["p"] > 0.3
    # mmpih far easier than pih at 0.128 breaks the second claim
    easy = t1.copy()
    easy.loc[4, "base_k"] = 58
    second = next(o for o in pred.observations(easy) if "multiple" in o["claim"])
    assert second["verdict"] == "does NOT hold" and second["p"] < 1e-6
    # robust worse than base on a row breaks the fourth
    worse = t1.copy()
    worse.loc[0, "robust_k"] = 0
    fourth = next(o for o in pred.observations(worse) if "robust" in o["claim"])
    assert fourth["verdict"] == "does NOT hold"


def _job(folder, name, study="friction", **metrics):
    path = folder / name
    path.mkdir(parents=True)
    trials = metrics.pop("trials")
    trials.to_csv(path / "trials.csv", index=False)
    return {"path": str(path), "study": study, **metrics}


def test_friction_tests_pair_the_trials(tmp_path):
    trial = np.arange(10)
    ok = np.array([True] * 10)
    jobs = [
        _job(
            tmp_path,
            "a",
            mu=0.05,
            eval_mu=0.05,
            trials=pd.DataFrame({"trial": trial, "success": ok, "mean_squeeze_N": 30 + trial}),
        ),
        _job(
            tmp_path,
            "b",
            mu=0.6,
            eval_mu=0.05,
            trials=pd.DataFrame(
                {"trial": trial, "success": trial < 2, "mean_squeeze_N": 10 + 0 * trial}
            ),
        ),
        _job(
            tmp_path,
            "c",
            mu=0.05,
            eval_mu=0.6,
            trials=pd.DataFrame({"trial": trial, "success": ok, "mean_squeeze_N": 30 + trial}),
        ),
        _job(
            tmp_path,
            "d",
            mu=0.6,
            eval_mu=0.6,
            trials=pd.DataFrame({"trial": trial, "success": ok, "mean_squeeze_N": 12 + 0 * trial}),
        ),
    ]
    out = pred.friction_tests(pd.DataFrame(jobs))
    low = out["squeeze_world_0.05"]
    assert low["DMP_0.05"] == pytest.approx(34.5) and low["DMP_0.6"] == pytest.approx(10)
    assert low["holds"] and low["p"] == pytest.approx(1 / 2**10)  # every pair the same sign
    cross = out["cross_low"]
    assert (cross["DMP_0.6"], cross["DMP_0.05"], cross["b"], cross["c"]) == (2, 10, 8, 0)
    assert cross["p"] == pytest.approx(2 / 2**8) and cross["holds"]


def test_friction_tests_pool_the_seeds_pairing_within_each(tmp_path):
    """Two seeds reuse the trial numbers 0-9 on different holes: the pairs are (seed, trial),
    so the pooled counts are the sums of each seed's own pairing, counted by hand here."""
    trial = np.arange(10)

    def cell(name, seed, mu, world, success, squeeze):
        frame = pd.DataFrame({"trial": trial, "success": success, "mean_squeeze_N": squeeze})
        return _job(tmp_path, name, mu=mu, eval_mu=world, seed=seed, trials=frame)

    jobs = [
        # seed 0: DMP_0.05 inserts all 10, DMP_0.6 only trials 0 and 1 (b = 8, c = 0)
        cell("a0", 0, 0.05, 0.05, trial >= 0, 30.0 + trial),
        cell("b0", 0, 0.6, 0.05, trial < 2, 20.0 + 0.5 * trial),
        # seed 1: DMP_0.05 fails trials 0-2, DMP_0.6 inserts all (b = 0, c = 3)
        cell("a1", 1, 0.05, 0.05, trial >= 3, 21.0 + 0.1 * trial),
        cell("b1", 1, 0.6, 0.05, trial >= 0, 20.0 + 0 * trial),
    ]
    out = pred.friction_tests(pd.DataFrame(jobs))
    cross = out["cross_low"]
    assert (cross["b"], cross["c"], cross["trials"], cross["seeds"]) == (8, 3, 20, 2)
    assert (cross["DMP_0.05"], cross["DMP_0.6"]) == (17, 12)
    assert cross["per_seed"] == {
        0: {"DMP_0.05": 10, "DMP_0.6": 2, "b": 8, "c": 0},
        1: {"DMP_0.05": 7, "DMP_0.6": 10, "b": 0, "c": 3},
    }
    # exact two-sided binomial of 8 against 3 discordant pairs
    from scipy.stats import binomtest

    assert cross["p"] == pytest.approx(binomtest(8, 11, 0.5).pvalue)
    assert not cross["holds"]  # p = 0.23
    squeeze = out["squeeze_world_0.05"]
    assert squeeze["pairs"] == 20
    assert squeeze["DMP_0.05"] == pytest.approx(
        (np.mean(30.0 + trial) + np.mean(21 + 0.1 * trial)) / 2
    )
    # 20 distinct positive differences: the exact one-sided p is 2^-20
    assert squeeze["holds"] and squeeze["p"] == pytest.approx(1 / 2**20)
    cells = {(c["policy"], c["world_mu"]): c for c in out["cells"]}
    assert cells[("DMP_0.6", 0.05)]["successes"] == 12 and cells[("DMP_0.6", 0.05)]["seeds"] == 2


def test_straight_table_counts_what_training_won_and_lost(tmp_path):
    trials = pd.DataFrame(
        {"trial": range(4), "success": [1, 1, 0, 0], "straight_success": [1, 0, 1, 0]}
    )
    jobs = [
        _job(
            tmp_path,
            f"s{s}",
            study="table1",
            task="pih",
            chamfer_ratio=0.128,
            method="base",
            seed=s,
            frame="target",
            trials=trials,
        )
        for s in range(2)
    ]
    table = pred.straight_table(pd.DataFrame(jobs))
    row = table.iloc[0]
    assert (row["straight"], row["base"], row["trials"], row["b"], row["c"]) == (4, 4, 8, 2, 2)
    assert row["decided_by_training"] == 0 and row["paper_base"] == 6


def test_a_straight_insertion_meets_the_fixture_with_the_holes_own_tilt():
    """Entry tilt (mcexp.sim.success.entry_tilt): the object comes down square, so its tilt
    from a hole turned by 2° is −2° when a corner first reaches the fixture's top."""
    scene = build_scene("pih", chamfer_ratio=0.385)
    poses = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, math.radians(2.0)]])
    with Simulator(scene) as sim:
        rows = straight_trials(sim, poses)
    assert abs(rows[0]["entry_tilt_deg"]) < 0.3
    assert rows[1]["entry_tilt_deg"] == pytest.approx(-2.0, abs=0.3)


def test_entry_tilt_skips_nan_steps_silently():
    """A trial whose every step is NaN (diverged, or padded past its end) has no entry tilt,
    and says so without numpy's all-NaN warning; a trial whose NaN steps come before it drops
    far below the fixture's top takes its tilt at its first finite step down there."""
    params = build_scene("pih", chamfer_ratio=0.385).params
    z = np.zeros((2, 4, 3))
    z[0] = np.nan
    z[1, :2] = np.nan
    z[1, 2:] = [0.0, -1.0, 0.3]  # a metre below the bore entrance, turned by 0.3 rad
    traj = SimpleNamespace(z=z, fixture=np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.1]]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        tilt = entry_tilt(traj, params)
    assert np.isnan(tilt[0])
    assert tilt[1] == pytest.approx(0.2)


def test_stability_test_pairs_dmp_st_with_dmp_unst(tmp_path):
    trial = np.arange(6)
    jobs = [
        _job(
            tmp_path,
            "st",
            study="stability",
            alpha4=1.0,
            trials=pd.DataFrame({"trial": trial, "success": True, "crossed_fraction": 0.0}),
        ),
        _job(
            tmp_path,
            "unst",
            study="stability",
            alpha4=0.0,
            trials=pd.DataFrame({"trial": trial, "success": trial < 1, "crossed_fraction": 0.4}),
        ),
    ]
    out = pred.stability_test(pd.DataFrame(jobs))
    assert (out["DMP_st"], out["DMP_unst"], out["b"], out["c"]) == (6, 1, 5, 0)
    assert out["p"] == pytest.approx(2 / 2**5) and out["holds"]
    assert out["crossed_unst"] == pytest.approx(0.4)


def test_section_writes_each_judgement_it_has_jobs_for():
    from mcexp.analysis.predictions_section import section
    from mcexp.core.paper import TABLE1

    # base counts three times the paper's of 60 trials: the rates are the paper's, deviance 0
    t1 = _t1([(t, r, 3 * base, 60, 55, 60, 1e-4) for (t, r), (base, _) in TABLE1.items()])
    no_jobs = pd.DataFrame(columns=["study", "task", "chamfer_ratio", "method", "path", "alpha4"])
    calibration = {
        "values": {"mu_hole": 0.5, "peg_length": 0.6},
        "order": ["peg_length", "mu_hole"],
        "cells": 8,
        "trials": 2,
        "deviance": 5.1,
        "pinned": {"peg_length": (0.5, 0.6), "mu_hole": None},
    }
    lines, tables = section(no_jobs, t1, None, calibration)
    assert lines[0] == "## Calibration and predictions"
    assert "(8 grid cells, 2 pose trials of its own seed per row)" in lines[2]
    assert "chose peg_length = 0.6, mu_hole = 0.5: deviance 5.10" in lines[2]
    assert lines[2].endswith("Pinned by the data: peg_length 0.5–0.6; mu_hole open.")
    fit = next(line for line in lines if "Table I's base rows" in line)
    assert fit.startswith("- met:") and "deviance 0.00 <= 11.07" in fit
    assert "pih 0.385 36/60 vs 12/20, p = 1" in fit
    # no proxy table: the third observation is left out, the other three judged
    observed = [line for line in lines if line.startswith("- holds:") and "p = " in line]
    assert len(observed) == 3 and len(tables["observations"]) == 3
    assert list(tables) == ["base_fit", "observations"]
    assert tables["base_fit"]["base"].tolist() == [3 * base for base, _ in TABLE1.values()]
    assert not any(line.startswith("###") and "Friction" in line for line in lines)
    # without Table I and a calibration only the heading is left
    assert section(no_jobs, t1.iloc[:0]) == (["## Calibration and predictions", ""], {})


def test_lateral_travel_is_the_tips_range_across_the_holes_axis():
    """evaluate.lateral_travel against a hand-made path: the object slides 40 mm sideways and
    back while the hole is turned, so only the motion across the hole's axis counts."""
    from types import SimpleNamespace

    from mcexp.core.params import TASKS
    from mcexp.experiment.evaluate import lateral_travel

    params = TASKS["mmpih"]
    th = math.radians(10.0)
    axis = np.array([math.cos(th), math.sin(th)])  # across the hole, in the world
    s = np.array([0.0, -0.01, 0.03, 0.0])  # along that direction (m)
    z = np.zeros((1, 4, 3))
    z[0, :, :2] = s[:, None] * axis + [0.0, 0.6]
    z[0, :, 2] = th  # the object turned as the hole: its tips keep their place across it
    traj = SimpleNamespace(z=z, fixture=np.array([[0.02, 0.0, th]]))
    assert lateral_travel(traj, params)[0] == pytest.approx(0.04, abs=1e-12)
    # motion along the hole's axis is not lateral travel
    z[0, :, :2] = s[:, None] * np.array([-axis[1], axis[0]]) + [0.0, 0.6]
    assert lateral_travel(traj, params)[0] == pytest.approx(0.0, abs=1e-12)
