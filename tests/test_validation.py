"""``mcexp validation``: every update's incumbent on the fixed validation poses, against
evaluating one incumbent directly (``Objective`` and ``evaluate_trials`` on the same poses),
the physics steps against the curve and the objective's controls, PPO's recorded curve read as
it is, and the figure."""

import numpy as np
import pandas as pd
import pytest
from baseline_helpers import derive, outcomes, tiny_job

from mcexp import cli
from mcexp.analysis.plots.baselines import validation_curves
from mcexp.experiment.config import criteria, pose_uncertainty
from mcexp.experiment.evaluate import evaluate_trials, trial_poses, validation_poses
from mcexp.experiment.jobfolder import JobResult, read_curve, read_policy
from mcexp.experiment.objective import Objective
from mcexp.experiment.replay import load_job
from mcexp.sim.rollout import Simulator
from mcexp.studies.validation import dmp_curve, incumbent_success, study

FULL_LENGTH = ["policy.duration=2.0", "task.chamfer_ratio=0.128"]
"""A tiny training but the paper's 2 s horizon: a straight insertion reaches the hole, so
the validation poses split into successes and failures."""


@pytest.fixture(scope="module")
def job(tmp_path_factory):
    return tiny_job(tmp_path_factory.mktemp("validation") / "pih" / "job", FULL_LENGTH)


def test_each_update_is_its_incumbent_evaluated_directly_on_the_validation_poses(job):
    ok = incumbent_success(job)
    cfg, scene, dmp, _, _, goal = load_job(job)
    policy = read_policy(job)
    incumbents = policy.incumbents
    poses = validation_poses(int(cfg.seed), pose_uncertainty(cfg), scene.params)
    assert ok.shape == (len(incumbents) + 1, len(poses)) == (3, 20)
    start = policy.start.reshape(dmp.shape)  # the default start: the spiral's (test_start)
    thetas = [start, *(t.reshape(dmp.shape) for t in incumbents)]
    with Simulator(scene) as sim:
        objective = Objective(sim, dmp, poses, goal)
        for k, theta in enumerate(thetas):
            rows, _ = evaluate_trials(objective, theta, criteria(cfg))
            assert ok[k].tolist() == [r["success"] for r in rows], k
    assert 0 < ok.sum() < ok.size  # the poses tell policies apart: the check can fail
    # the validation poses are not the job's test trials
    test = trial_poses([cfg.eval.seed, cfg.seed], pose_uncertainty(cfg), scene.params, 20)
    assert not np.allclose(test, poses)


def test_the_curve_counts_the_physics_steps_the_training_simulated(job):
    curve = dmp_curve(job)
    _, scene, dmp, theta, _, goal = load_job(job)
    with Simulator(scene) as sim:
        steps = Objective(sim, dmp, scene.nominal_pose()[None], goal).controls(theta[None])
    simulated = read_curve(job)["simulated"].tolist()
    expected = [0, simulated[0], simulated[0] + simulated[1]]
    assert curve["rollouts"].tolist() == expected
    assert curve["physics_steps"].tolist() == [r * steps.shape[-2] for r in expected]
    assert curve["update"].tolist() == [0, 1, 2]
    assert curve["validation_success"].tolist() == pytest.approx(
        (incumbent_success(job).sum(axis=1) / 20).tolist()
    )
    assert set(curve["curve"]) == {"robust, PI-BB"} and set(curve["method"]) == {"robust"}


def test_ppo_curves_are_read_as_recorded_and_training_free_methods_left_out(job, tmp_path):
    source = JobResult.read(job)
    ppo = pd.DataFrame(  # some columns of an RL job's curve (mcexp.experiment.rl)
        {
            "update": [1, 2, 3],
            "mean_total": [30.0, 20.0, 15.0],
            "physics_steps": [8_000, 16_000, 24_000],
            "validation_success": [0.1, 0.25, 0.4],
        }
    )
    derive(
        source,
        tmp_path / "rl" / "ppo",
        method="ppo",
        seed=0,
        budget=10,
        curve=ppo,
        success=outcomes(4),
        ratio=0.385,
    )
    derive(source, tmp_path / "rl" / "spiral", method="spiral", seed=0, success=outcomes(2))
    curves, notes = study([tmp_path / "rl"])
    assert curves["physics_steps"].tolist() == [8_000, 16_000, 24_000]
    assert curves["validation_success"].tolist() == [0.1, 0.25, 0.4]
    assert set(curves["curve"]) == {"ppo ×10"}
    assert notes == ["rl/spiral: spiral does not train: no curve"]
    derive(source, tmp_path / "bad" / "ppo", method="ppo", seed=0, budget=1, success=outcomes(1))
    with pytest.raises(ValueError, match=r"curve\.csv has no column physics_steps"):
        study([tmp_path / "bad"])
    only, _ = study([tmp_path / "rl", job.parent], methods=["robust"])
    assert set(only["method"]) == {"robust"}


def test_the_command_writes_the_curves_and_the_figure(job, tmp_path, capsys):
    out = tmp_path / "out"
    cli.main(["validation", str(job.parent), "--out", str(out)])
    assert "1 jobs in" in capsys.readouterr().out
    curves = pd.read_csv(out / "validation.csv")
    assert len(curves) == 3 and (out / "validation.png").exists()
    assert (out / "validation.svg").exists()
    with pytest.raises(SystemExit) as exit_:
        cli.main(["validation", str(tmp_path / "nowhere")])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"mcexp validation: error: no such folder: {tmp_path / 'nowhere'}"]


def test_the_figure_has_a_panel_per_row_and_a_line_per_job():
    rows = []
    for task, ratio, name, seeds in (
        ("pih", 0.385, "robust, PI-BB", 3),
        ("mmpih", 0.128, "robust, CMA-ES", 1),
        ("mmpih", 0.128, "ppo ×1", 2),
    ):
        for seed in range(seeds):
            for k in range(4):
                rows.append(
                    {
                        "task": task,
                        "chamfer_ratio": ratio,
                        "curve": name,
                        "seed": seed,
                        "job": f"{name}{seed}{task}",
                        "physics_steps": 1000 * k,
                        "validation_success": k / 4,
                    }
                )
    fig = validation_curves(pd.DataFrame(rows))
    visible = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title() for ax in visible] == [
        "pih, chamfer ratio 0.385",
        "mmpih, chamfer ratio 0.128",
    ]
    assert [len(ax.lines) for ax in visible] == [3, 3]
    assert all(len(line.get_xdata()) == 3 for line in visible[0].lines)  # zero steps left out
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    names = ("robust, PI-BB", "robust, CMA-ES", "ppo ×1")
    assert labels == [f"{n} (one line per seed)" for n in names]


def test_a_curve_trained_under_the_papers_literal_cost_says_so(job):
    from mcexp.experiment.jobfolder import read_config
    from mcexp.studies.validation import _identity

    cfg = read_config(job)
    assert _identity(job, cfg)["curve"] == "robust, PI-BB"
    cfg.cost.terminal = "pose"  # cost=paper: Eq. Phiz at the grasp centre
    ident = _identity(job, cfg)
    assert ident["curve"] == "robust, PI-BB (paper Φ)" and ident["method"] == "robust (paper Φ)"
