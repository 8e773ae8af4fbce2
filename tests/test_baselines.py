"""``mcexp baselines``: every method beside the robust DMP on the same trials.

The folders are derived from one real tiny job (``baseline_helpers``); every expected count,
p-value and physics-step total is computed here from the hand-made outcomes (the binomial by
direct summation, the steps from the objective's own controls), not copied from a run."""

import json
import math

import numpy as np
import pandas as pd
import pytest
from baseline_helpers import derive, outcomes, tiny_job

from mcexp import cli
from mcexp.analysis import feedback
from mcexp.analysis.baselines import (
    PairingError,
    baselines,
    costs,
    job_table,
    main,
    steps_per_rollout,
    verdict,
    verdict_lines,
)
from mcexp.analysis.stats import mcnemar
from mcexp.core.dmp import DMP
from mcexp.core.paper import TABLE1
from mcexp.experiment.jobfolder import JobResult, read_config, read_metrics
from mcexp.experiment.objective import Objective
from mcexp.experiment.replay import load_job
from mcexp.sim.rollout import Simulator

ROBUST = {0: outcomes(15), 1: outcomes(12, first=4), 2: outcomes(18)}
SPIRAL = {0: outcomes(5), 1: outcomes(6), 2: outcomes(10, first=5)}
BASE = {0: outcomes(16), 1: outcomes(12, first=4), 2: outcomes(18, first=1)}


def binomial_p(b: int, c: int) -> float:
    """Two-sided exact binomial test of ``b`` of ``b + c`` at 1/2, summed by hand."""
    n = b + c
    if n == 0 or b == c:
        return 1.0
    return min(1.0, 2 * sum(math.comb(n, i) for i in range(min(b, c) + 1)) / 2**n)


@pytest.fixture(scope="module")
def source(tmp_path_factory):
    return JobResult.read(tiny_job(tmp_path_factory.mktemp("tiny") / "job"))


@pytest.fixture(scope="module")
def results(source, tmp_path_factory):
    """A robust sweep (3 seeds), a baselines sweep (spiral, 3 seeds), the base DMP (3 seeds)
    and two PPO budgets (seed 0), all on pih 0.385."""
    root = tmp_path_factory.mktemp("results")
    for seed in range(3):
        derive(
            source,
            root / "pih" / f"robust{seed}",
            method="robust",
            seed=seed,
            success=ROBUST[seed],
            rollouts=3000 + seed,
            wall_s=30.0 + seed,
        )
        derive(
            source,
            root / "pih" / f"base{seed}",
            method="base",
            seed=seed,
            success=BASE[seed],
            rollouts=981,
            wall_s=10.0,
        )
        derive(
            source,
            root / "pih_baselines" / f"spiral{seed}",
            method="spiral",
            seed=seed,
            success=SPIRAL[seed],
            rollouts=20,
            wall_s=1.0,
        )
    for budget, k in ((1, 2), (10, 20)):
        derive(
            source,
            root / "pih_rl" / f"ppo{budget}",
            method="ppo",
            seed=0,
            budget=budget,
            success=outcomes(k),
            rollouts=1000 * budget,
            wall_s=100.0 * budget,
        )
    return root


def test_the_mcnemar_test_against_the_robust_dmp_is_the_hand_computed_binomial(results):
    table, _, _ = baselines([results / "pih", results / "pih_baselines"])
    row = table.set_index("method").loc["spiral"]
    gains = sum(int((ROBUST[s] & ~SPIRAL[s]).sum()) for s in range(3))
    losses = sum(int((SPIRAL[s] & ~ROBUST[s]).sum()) for s in range(3))
    assert (row["gains"], row["losses"]) == (gains, losses)
    assert row["p"] == pytest.approx(binomial_p(gains, losses), rel=1e-12)
    assert (row["success"], row["trials"], row["seeds"]) == (21, 60, 3)
    assert row["paired_trials"] == 60 and row["paired_seeds"] == 3
    assert row["verdict"] == ("robust ahead" if binomial_p(gains, losses) < 0.05 else "level")
    base = table.set_index("method").loc["base"]
    b = sum(int((ROBUST[s] & ~BASE[s]).sum()) for s in range(3))
    c = sum(int((BASE[s] & ~ROBUST[s]).sum()) for s in range(3))
    assert (base["gains"], base["losses"]) == (b, c) and b + c > 0
    assert base["p"] == pytest.approx(binomial_p(b, c))
    assert base["verdict"] == "level" and binomial_p(b, c) >= 0.05


def test_the_verdict_is_ahead_or_behind_only_below_five_percent():
    assert mcnemar(10, 0) == pytest.approx(2 / 2**10)
    assert verdict(10, 0, mcnemar(10, 0)) == "robust ahead"
    assert verdict(0, 10, mcnemar(0, 10)) == "robust behind"
    # 5:0 looks one-sided, but 2 / 2**5 = 0.0625 is not below 0.05
    assert binomial_p(5, 0) == pytest.approx(0.0625)
    assert verdict(5, 0, mcnemar(5, 0)) == "level"
    assert verdict(6, 0, mcnemar(6, 0)) == "robust ahead"  # 2 / 64
    assert verdict(3, 3, mcnemar(3, 3)) == "level"
    assert verdict(1, 0, 0.0499) == "robust ahead" and verdict(1, 0, 0.05) == "level"
    assert verdict(0, 0, math.nan) == "level"


def test_trials_that_differ_are_not_paired(source, tmp_path, capsys):
    for seed in range(2):
        derive(
            source,
            tmp_path / "pih" / f"robust{seed}",
            method="robust",
            seed=seed,
            success=ROBUST[seed],
        )
        shift = {3: 0.5} if seed == 1 else None
        derive(
            source,
            tmp_path / "other" / f"spiral{seed}",
            method="spiral",
            seed=seed,
            success=SPIRAL[seed],
            dx_shift=shift,
        )
    with pytest.raises(PairingError, match=r"pih 0.385 seed 1: spiral and robust: trial 3 has"):
        baselines([tmp_path / "pih", tmp_path / "other"])
    with pytest.raises(SystemExit) as exit_:
        main([str(tmp_path / "pih"), str(tmp_path / "other")])
    assert exit_.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "not the same trials" in lines[0]
    assert lines[0].startswith("mcexp baselines: error: pih 0.385 seed 1")
    # other trial indices: refused too
    short = tmp_path / "short"
    derive(source, short / "spiral0", method="spiral", seed=0, success=outcomes(3, n=10))
    with pytest.raises(PairingError, match="not the same trials"):
        baselines([tmp_path / "pih", short])


def test_physics_steps_are_the_objectives_controls_times_the_rollouts(results):
    job = results / "pih" / "robust0"
    cfg, scene, dmp, theta, _, goal = load_job(job)
    with Simulator(scene) as sim:
        poses = scene.nominal_pose()[None]
        tiny = Objective(sim, dmp, poses, goal).controls(theta[None]).shape[-2]
        paper = Objective(sim, DMP(4, 8, 2.0, 0.01), poses, goal).controls(np.zeros((1, 4, 8)))
    assert steps_per_rollout(cfg.policy.duration, cfg.policy.dt, cfg.physics.timestep) == tiny
    assert steps_per_rollout(2.0, 0.01, scene.params.timestep) == paper.shape[-2]
    jobs, _ = job_table([results / "pih"])
    robust0 = jobs[(jobs["method"] == "robust") & (jobs["seed"] == 0)].iloc[0]
    assert robust0["physics_steps"] == read_metrics(job).training.rollouts_simulated * tiny
    with pytest.raises(ValueError, match=r"whole multiple of physics\.timestep"):
        steps_per_rollout(2.0, 0.01, 0.003)


def test_the_verdicts_in_words_and_the_costs_per_method(results):
    table, _, _ = baselines([results / "pih", results / "pih_baselines", results / "pih_rl"])
    words = verdict_lines(table)
    spiral = table.set_index("method").loc["spiral"]
    assert words.startswith("- **pih 0.385**: the robust DMP inserts 45/60; ")
    assert f"ahead of spiral (21/60, {spiral['gains']:.0f}:{spiral['losses']:.0f}, p = " in words
    assert "level with base (" in words and ": not significant)" in words
    paid = costs(table).set_index("method")
    assert paid.loc["robust", "over_robust"] == 1.0
    steps = table.set_index("method")["physics_steps_per_job"]
    assert paid.loc["spiral", "over_robust"] == pytest.approx(steps["spiral"] / steps["robust"])
    assert paid.loc["ppo ×10", "wall_s_per_job"] == 1000.0 and paid.loc["ppo ×1", "rows"] == 1


def test_the_table_names_methods_left_out_budgets_and_the_papers_numbers(results):
    table, jobs, notes = baselines([results / "pih", results / "pih_rl"])
    assert list(table["method"]) == ["base", "robust", "ppo ×1", "ppo ×10"]
    assert "spiral: no job folders among the results given: left out" in notes
    assert "straight: no job folders among the results given: left out" in notes
    assert not any("counted, not paired" in n or "left out there" in n for n in notes)
    by = table.set_index("method")
    assert by.loc["base", "paper_of_20"] == TABLE1["pih", 0.385][0]
    assert by.loc["robust", "paper_of_20"] == TABLE1["pih", 0.385][1]
    assert by["paper_of_20"].drop(["base", "robust"]).isna().all()
    assert by.loc["ppo ×10", "success"] == 20 and by.loc["ppo ×10", "seeds"] == 1
    ppo = by.loc["ppo ×10"]
    assert ppo["paired_seeds"] == 1 and ppo["gains"] == 0
    assert ppo["losses"] == int((~ROBUST[0]).sum())
    steps = jobs["steps_per_rollout"].iloc[0]
    assert by.loc["robust", "physics_steps_per_job"] == pytest.approx(3001 * steps)
    assert by.loc["robust", "wall_s_per_job"] == pytest.approx(31.0)
    assert by.loc["ppo ×10", "physics_steps_per_job"] == 10_000 * steps
    assert by.loc["robust", "verdict"] == "reference"


def test_a_job_off_table_one_is_left_out_and_two_jobs_of_one_cell_are_refused(
    source, results, tmp_path
):
    derive(
        source,
        tmp_path / "odd" / "robust0",
        method="robust",
        seed=0,
        ratio=0.3,
        success=outcomes(3),
    )
    jobs, notes = job_table([tmp_path / "odd"])
    assert jobs.empty and notes == ["1 job(s) not on a Table I row: left out"]
    derive(source, tmp_path / "again" / "robust0", method="robust", seed=0, success=outcomes(3))
    with pytest.raises(ValueError, match=r"several jobs for pih 0\.385 robust seed 0"):
        job_table([results / "pih", tmp_path / "again"])
    derive(
        source,
        tmp_path / "small" / "robust0",
        method="robust",
        seed=0,
        ratio=0.128,
        success=outcomes(3),
    )
    _, _, notes = baselines([results / "pih_baselines", tmp_path / "small"])
    assert "spiral: no jobs on pih 0.128: left out there" in notes
    assert "robust: no jobs on pih 0.385: left out there" in notes
    cmaes = tmp_path / "cmaes" / "robust0"
    derive(source, cmaes, method="robust", seed=0, optimizer="cmaes", success=outcomes(3))
    jobs, _ = job_table([results / "pih", tmp_path / "cmaes"])
    assert "robust (CMA-ES)" in set(jobs["method"])
    assert read_config(cmaes).method.name == "robust"


def test_the_command_writes_csv_and_markdown_and_refuses_a_bad_path(results, tmp_path, capsys):
    out = tmp_path / "out"
    cli.main(["baselines", str(results / "pih"), str(results / "pih_baselines"), "--out", str(out)])
    printed = capsys.readouterr().out
    table = pd.read_csv(out / "baselines.csv")
    assert set(table["method"]) == {"base", "robust", "spiral"}
    assert len(pd.read_csv(out / "baselines_jobs.csv")) == 9
    assert json.loads((out / "baselines.json").read_text())["notes"][0].startswith("straight:")
    # the derived jobs keep no frames: an empty early-warning table, with its columns
    assert list(pd.read_csv(out / "feedback.csv").columns) == list(feedback.COLUMNS)
    assert list(pd.read_csv(out / "feedback_summary.csv").columns) == list(feedback.SUMMARY)
    text = (out / "baselines.md").read_text()
    assert text == printed.rstrip("\n") + "\n"
    assert "| pih 0.385 | spiral | 21/60 | 3 |" in text and "ppo ×1: no job folders" in text
    with pytest.raises(SystemExit) as exit_:
        cli.main(["baselines", str(tmp_path / "nowhere")])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"mcexp baselines: error: no such folder: {tmp_path / 'nowhere'} (a folder of job folders)"
    ]
    with pytest.raises(SystemExit) as exit_:
        cli.main(["baselines", "--help"])
    assert exit_.value.code == 0
    assert capsys.readouterr().out.startswith("usage: mcexp baselines ")


# ------------------------------------------------------------------ the early warning


def test_auc_counts_the_pairs_a_failing_trial_is_above_ties_half():
    favourable, pairs = feedback.auc([3.0, 1.0, 2.0], [0.0, 2.0])
    # (3>0, 3>2), (1>0), (2>0, 2=2 half): 4.5 of 6 pairs
    assert (favourable, pairs) == (4.5, 6)


def test_the_leave_one_out_r2_is_the_brute_force_refit(rng):
    n = 30
    groups = np.repeat([0, 1, 2], 10)
    x = rng.normal(size=(n, 3))
    x[:, 2] = 1.0  # does not vary: dropped
    y = 2.0 * x[:, 0] - x[:, 1] + 0.5 * groups + rng.normal(scale=0.5, size=n)
    design = np.column_stack([groups[:, None] == np.arange(3)[None, :], x[:, :2]]).astype(float)
    press = 0.0
    for i in range(n):
        keep = np.arange(n) != i
        coef, *_ = np.linalg.lstsq(design[keep], y[keep], rcond=None)
        press += (y[i] - design[i] @ coef) ** 2
    means = np.array([y[groups == g].mean() for g in groups])
    expected = 1 - press / np.sum((y - means) ** 2)
    assert 0.5 < expected < 1
    assert feedback.loo_r2(x, y, groups) == pytest.approx(expected, rel=1e-9)
    assert feedback.loo_r2(np.zeros((n, 2)), rng.normal(size=n), groups) == 0.0  # no signal


def test_earliest_is_the_first_time_from_which_the_values_stay_above_the_level():
    t = [0.0, 1.0, 2.0, 3.0, 4.0]
    assert feedback.earliest(t, [0.5, 0.95, 0.8, 0.92, 0.97]) == 3.0
    assert feedback.earliest(t, [0.95] * 5) == 0.0
    assert np.isnan(feedback.earliest(t, [0.95, 0.95, 0.95, 0.95, 0.5]))


def frames(success, stop: int, n_frames: int = 20, kc_force: bool = False) -> dict:
    """Pads descending 1 mm a frame, the same set points in every trial; a failing trial's
    pads stop descending after frame ``stop`` (the peg landed on the fixture's wall)."""
    b = len(success)
    f = np.arange(n_frames)
    height = np.where(np.asarray(success)[:, None], f[None, :], np.minimum(f, stop)[None, :])
    pivots = np.zeros((b, n_frames, 2, 2))
    pivots[..., 0, 0], pivots[..., 1, 0] = -0.02, 0.02
    pivots[..., :, 1] = (0.5 - 1e-3 * height)[..., None]
    controls = pivots[:1].repeat(b, axis=0) - 0.001  # the plan's, ahead of every trial's pads
    controls[:, :, :, 1] = (0.5 - 1e-3 * f - 0.002)[None, :, None]
    return {
        "state": np.zeros((b, n_frames, 19), dtype=np.float32),
        "controls": controls,
        "pivots": pivots,
        "fixture": np.zeros((b, 3)),
        "steps": 16 * f,
    }


def test_the_warning_comes_when_the_failing_trials_pads_stop(source, tmp_path):
    stop = 9
    for seed in range(2):
        ok = outcomes(12, first=seed)
        derive(
            source,
            tmp_path / "pih" / f"base{seed}",
            method="base",
            seed=seed,
            success=ok,
            frames=frames(ok, stop),
        )
    jobs, _ = job_table([tmp_path / "pih"])
    sep = feedback.separation(jobs)
    cfg = read_config(tmp_path / "pih" / "base0")
    time = (16 * np.arange(20) + 1) * cfg.physics.timestep
    assert sep["time_s"].tolist() == pytest.approx(time.tolist())
    # the frames up to the stop are the same in every trial; after it every pair is ordered
    assert sep["auc"].tolist() == [0.5] * (stop + 1) + [1.0] * (19 - stop)
    assert sep["varied"].tolist() == [False] * (stop + 1) + [True] * (19 - stop)
    (row,) = feedback.summary(sep).itertuples()
    assert row.first_contact_s == pytest.approx(time[stop + 1])
    assert row.tells_at_s == pytest.approx(time[stop + 1])
    assert row.lead_s == pytest.approx(time[-1] - time[stop + 1])
    assert (row.trials, row.failures, row.jobs) == (40, 16, 2)
    # the spring force ranks as the position does: the set points are the same in every trial
    m = feedback.measurements(tmp_path / "pih" / "base0")
    push = -m["force"][..., [1, 3]].sum(axis=-1)
    height = m["pivots"][..., [1, 3]].mean(axis=-1)
    ok = m["success"]
    for f in range(20):
        assert feedback.auc(push[~ok, f], push[ok, f]) == feedback.auc(
            height[~ok, f], height[ok, f]
        )


def test_the_early_warning_in_words():
    early = pd.DataFrame(
        {
            "task": ["pih", "mmpih"],
            "chamfer_ratio": [0.385, 0.128],
            "method": ["base", "robust"],
            "first_contact_s": [1.0, 0.5],
            "tells_at_s": [1.25, np.nan],
            "lead_s": [0.75, np.nan],
            "r2_offset_then": [0.4, np.nan],
        }
    )
    text = feedback.in_words(early)
    assert text.startswith("Of 2 groups, 1 tell their failing trials apart")
    assert (
        "pih 0.385 base at 1.25 s (0.25 s after the first contact, 0.75 s before the end)" in text
    )
    assert "a fraction 0.40 of the variance" in text
    assert "nothing to tell apart" in feedback.in_words(early.iloc[:0])


@pytest.mark.parametrize("command", ["baselines", "validation"])
def test_an_unwritable_out_is_refused_before_any_work(command, results, tmp_path, capsys):
    (tmp_path / "file").write_text("")
    blocked = tmp_path / "file" / "out"
    with pytest.raises(SystemExit) as exit_:
        cli.main([command, str(results / "pih"), "--out", str(blocked)])
    assert exit_.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and f"--out {blocked}: cannot write in" in lines[0]


def test_the_pivot_is_one_row_per_table1_row_with_each_methods_count_and_mark(results):
    from mcexp.analysis.baselines import MARKS, pivot

    table, _, _ = baselines([results / "pih", results / "pih_baselines", results / "pih_rl"])
    wide = pivot(table)
    assert len(wide) == table[["task", "chamfer_ratio"]].drop_duplicates().shape[0]
    assert list(wide.columns[:1]) == ["row"] and wide.columns[-1] == "paper (base, robust)"
    for _, r in table.iterrows():
        cell = wide.set_index("row").loc[f"{r['task']} {r['chamfer_ratio']:g}", r["method"]]
        assert cell.startswith(f"{r['success']}/{r['trials']}")
        mark = {"robust behind": "▲", "robust ahead": "▼", "level": "="}.get(r["verdict"], "")
        assert (mark in cell) and (MARKS.get(r["verdict"], "") == mark)
    robust = table[table["method"] == "robust"].iloc[0]
    assert wide.iloc[0]["robust"] == f"{robust['success']}/{robust['trials']}"  # no mark
    assert wide.iloc[0]["paper (base, robust)"].count(",") == 1


def test_the_pivot_names_a_cells_seeds_where_they_differ_from_the_robust_dmps(results):
    from mcexp.analysis.baselines import pivot

    table, _, _ = baselines([results / "pih", results / "pih_baselines", results / "pih_rl"])
    robust = int(table.loc[table["method"] == "robust", "seeds"].iloc[0])
    others = table.index[table["method"] != "robust"]
    assert robust > 1 and len(others) >= 2
    fewer = table.copy()
    fewer.loc[others[0], "seeds"] = 1
    fewer.loc[others[1], "seeds"] = 2 if robust != 2 else 3
    wide = pivot(fewer).set_index("row")

    def cell(i):
        r = fewer.loc[i]
        return wide.loc[f"{r['task']} {r['chamfer_ratio']:g}", r["method"]]

    n = int(fewer.loc[others[1], "seeds"])
    assert cell(others[0]).endswith(" (1 seed)")
    assert cell(others[1]).endswith(f" ({n} seeds)")
    assert "seed" not in "".join(pivot(table)["robust"])


def test_ppo_acting_less_often_is_named_by_its_rate():
    from mcexp.analysis.baselines import METHODS, method_label

    def config(**rl):
        return {"rl": {"budget": 1.0, **rl}, "policy": {"dt": 0.01}, "cost": {"terminal": "tip"}}

    assert method_label("ppo", None, config()) == "ppo ×1"  # before rl.hold existed
    assert method_label("ppo", None, config(hold=1)) == "ppo ×1"
    assert (
        method_label("ppo", None, config(hold=10)) == "ppo ×1 (10 Hz)"
        and "ppo ×1 (10 Hz)" in METHODS
    )
    assert method_label("ppo", None, config(hold=4, budget=10)) == "ppo ×10 (25 Hz)"
    paper = {**config(hold=10), "cost": {"terminal": "pose"}}
    assert method_label("ppo", None, paper) == "ppo ×1 (10 Hz) (paper Φ)"


def test_ppo_trained_in_the_proxy_world_is_its_own_row_paired_with_the_robust_dmp(
    source, results, tmp_path
):
    from mcexp.analysis.baselines import method_label, pivot

    proxy = tmp_path / "pih_rl_proxy"
    success = {0: outcomes(9), 1: outcomes(14, first=3)}
    for seed, k in success.items():
        derive(
            source,
            proxy / f"ppo{seed}",
            method="ppo",
            seed=seed,
            budget=1,
            world="proxy",
            success=k,
            rollouts=1000,
            wall_s=100.0,
        )
    assert method_label("ppo", None, read_config(proxy / "ppo0")) == "ppo_dr ×1"
    table, _, notes = baselines([results / "pih", results / "pih_rl", proxy])
    assert list(table["method"]) == ["base", "robust", "ppo ×1", "ppo ×10", "ppo_dr ×1"]
    assert "ppo_dr ×1: no job folders among the results given: left out" not in notes
    row = table.set_index("method").loc["ppo_dr ×1"]
    gains = sum(int((ROBUST[s] & ~success[s]).sum()) for s in success)
    losses = sum(int((success[s] & ~ROBUST[s]).sum()) for s in success)
    assert (row["success"], row["trials"], row["seeds"]) == (9 + 14, 40, 2)
    assert (row["gains"], row["losses"]) == (gains, losses)
    assert row["p"] == pytest.approx(binomial_p(gains, losses), rel=1e-12)
    assert pivot(table).columns.tolist().index("ppo_dr ×1") == 5  # row, base, robust, ppo ×1, ×10
    _, _, without = baselines([results / "pih", results / "pih_rl"])
    assert "ppo_dr ×1: no job folders among the results given: left out" in without
