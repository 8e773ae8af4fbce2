"""``method.start``: a robust training that starts at the spiral search projected onto the
DMP starts exactly there (its first update's mean costs what the start costs), keeps the
start in ``policy.npz``, and its validation curve's update 0 is the start; the projection
against a least-squares fit built from unit-weight rollouts; the straight start and base
unchanged; bad values refused."""

import numpy as np
import pytest
from baseline_helpers import tiny_job
from hydra import compose, initialize_config_dir
from hydra.errors import ConfigCompositionException

from mcexp.core.spiral import SpiralRule, spiral_for, spiral_setpoints
from mcexp.experiment.app import CONF_DIR
from mcexp.experiment.config import ConfigError, cost_params, criteria, pose_uncertainty, validate
from mcexp.experiment.evaluate import evaluate_trials, validation_poses
from mcexp.experiment.jobfolder import read_curve, read_policy
from mcexp.experiment.objective import Objective
from mcexp.experiment.replay import load_job
from mcexp.sim.rollout import Simulator
from mcexp.studies.validation import incumbent_success

FULL_LENGTH = ["policy.duration=2.0", "task.chamfer_ratio=0.128"]
"""A tiny training over the paper's 2 s horizon, so that the spiral has room to sweep."""


@pytest.fixture(scope="module")
def spiral_job(tmp_path_factory):
    folder = tmp_path_factory.mktemp("start") / "pih" / "spiral"
    return tiny_job(folder, [*FULL_LENGTH, "method.start=spiral"])


def _spiral_projection(cfg, scene, dmp, u0, goal) -> np.ndarray:
    """The spiral's set points fitted by a design matrix of unit-weight rollouts (not
    :meth:`DMP.fit`'s weight modes): ``(K·P,)``."""
    spiral = spiral_for(SpiralRule(), pose_uncertainty(cfg), scene.params)
    u = spiral_setpoints(spiral, u0, goal, dmp.times)
    straight = dmp.rollout(np.zeros(dmp.shape), u0, goal)
    theta = np.zeros(dmp.shape)
    for k in range(dmp.n_dims):
        columns = []
        for j in range(dmp.n_basis):
            unit = np.zeros(dmp.shape)
            unit[k, j] = 1.0
            columns.append(dmp.rollout(unit, u0, goal)[:, k] - straight[:, k])
        theta[k] = np.linalg.lstsq(np.stack(columns, axis=1), u[:, k] - straight[:, k])[0]
    return theta.ravel()


def test_the_start_is_the_spiral_projected_onto_the_dmp(spiral_job):
    cfg, scene, dmp, _, u0, goal = load_job(spiral_job)
    start = read_policy(spiral_job).start
    assert start is not None and start.shape == (dmp.n_weights,)
    assert start == pytest.approx(_spiral_projection(cfg, scene, dmp, u0, goal), abs=1e-9)
    assert np.abs(start).max() > 1e-3  # a sweep, not the straight insertion


def test_the_training_starts_at_the_start(spiral_job):
    cfg, scene, dmp, _, _, goal = load_job(spiral_job)
    policy = read_policy(spiral_job)
    with Simulator(scene) as sim:
        objective = Objective(
            sim, dmp, policy.scenario_poses, goal, params=cost_params(cfg, scene.params)
        )
        cost = objective.evaluate(policy.start.reshape(1, *dmp.shape)).weighted[0]
    assert read_curve(spiral_job)["mean_total"].iloc[0] == pytest.approx(cost, rel=1e-9)


def test_the_validation_curve_starts_at_the_start(spiral_job):
    ok = incumbent_success(spiral_job)
    cfg, scene, dmp, _, _, goal = load_job(spiral_job)
    poses = validation_poses(int(cfg.seed), pose_uncertainty(cfg), scene.params)
    start = read_policy(spiral_job).start.reshape(dmp.shape)
    with Simulator(scene) as sim:
        rows, _ = evaluate_trials(Objective(sim, dmp, poses, goal), start, criteria(cfg))
        straight, _ = evaluate_trials(
            Objective(sim, dmp, poses, goal), np.zeros(dmp.shape), criteria(cfg)
        )
    assert ok[0].tolist() == [r["success"] for r in rows]
    # the two starts differ on these poses, so the check above tells them apart
    assert [r["success"] for r in rows] != [r["success"] for r in straight]


def test_a_straight_start_keeps_no_start_and_base_has_no_start(tmp_path):
    """The straight start trains from Θ = 0 and writes the policy.npz of before starts;
    base plans for the estimate alone and has no start; robust and robust_dr default to
    the spiral's."""
    job = tiny_job(tmp_path / "pih" / "straight", [*FULL_LENGTH, "method.start=straight"])
    assert read_policy(job).start is None
    cfg, scene, dmp, _, _, goal = load_job(job)
    poses = read_policy(job).scenario_poses
    with Simulator(scene) as sim:
        objective = Objective(sim, dmp, poses, goal, params=cost_params(cfg, scene.params))
        cost = objective.evaluate(np.zeros((1, *dmp.shape))).weighted[0]
    assert read_curve(job)["mean_total"].iloc[0] == pytest.approx(cost, rel=1e-9)
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["+task=pih", "method=base"])
        assert "start" not in cfg.method
        with pytest.raises(ConfigCompositionException):
            compose("config", overrides=["+task=pih", "method=base", "method.start=spiral"])
        for method in ("robust", "robust_dr"):
            cfg = compose("config", overrides=["+task=pih", f"method={method}"])
            assert cfg.method.start == "spiral"  # the default (the start stage's rule)


def test_an_unknown_start_is_refused_in_one_line():
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["+task=pih", "method.start=zigzag"])
    with pytest.raises(ConfigError) as err:
        validate(cfg)
    assert str(err.value) == "method.start='zigzag': must be 'straight' or 'spiral'"
