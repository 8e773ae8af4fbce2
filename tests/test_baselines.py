"""``mcexp baselines``: every method beside the robust DMP on the same trials.

The folders are derived from one real tiny job (``baseline_helpers``); every expected count,
p-value and physics-step total is computed here from the hand-made outcomes (the binomial by
direct summation, the steps from the objective's own controls), not copied from a run."""

import math

import numpy as np
import pandas as pd
import pytest
from baseline_helpers import derive, outcomes, tiny_job

from mcexp import cli
from mcexp.analysis.baselines import (
    PairingError,
    baselines,
    job_table,
    main,
    steps_per_rollout,
    verdict,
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


def test_the_table_names_methods_left_out_budgets_and_the_papers_numbers(results):
    table, jobs, notes = baselines([results / "pih", results / "pih_rl"])
    assert list(table["method"]) == ["base", "robust", "ppo ×1", "ppo ×10"]
    assert "spiral: no job folders among the results given: left out" in notes
    assert "straight: no job folders among the results given: left out" in notes
    assert not any("counted, not paired" in n for n in notes)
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
