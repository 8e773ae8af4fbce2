"""The batch evaluation: rollouts in one batch, costs per scenario, divergence penalty."""

import json
import os

import numpy as np
import pytest

from mcexp.core import costs
from mcexp.core.dmp import DMP
from mcexp.experiment.objective import Objective, divergence_penalty, trajectory_costs
from mcexp.sim.rollout import Simulator
from mcexp.sim.scene import build_scene


@pytest.fixture(scope="module")
def objective():
    scene = build_scene("pih")
    with Simulator(scene) as sim:
        dmp = DMP(4, 4, 0.4, 0.01)
        goal = scene.grasp_controls(scene.start_pose() - [0, 0.02, 0]).ravel()
        poses = np.array([[0, 0, 0], [0.001, 0, 0.05], [-0.001, 0, -0.05]])
        yield Objective(sim, dmp, poses, goal, weights=[2, 1, 1])


def test_evaluation_matches_one_rollout_at_a_time(objective, rng):
    theta = rng.normal(scale=0.002, size=(2, 4, 4))
    ev = objective.evaluate(theta)
    assert ev.total.shape == (2, 3) and ev.weighted.shape == (2,)
    np.testing.assert_allclose(ev.weighted, ev.total @ [0.5, 0.25, 0.25])
    sim = objective.sim
    for r in range(2):
        controls = objective.controls(theta[r : r + 1])
        for s, pose in enumerate(objective.poses):
            traj = sim.rollout_reference(controls, pose)
            one = trajectory_costs(
                traj,
                theta[r : r + 1],
                objective.targets[s : s + 1],
                sim,
                objective.params,
                every=objective.substeps,
            )
            for name in costs.COMPONENTS:
                assert ev.components[name][r, s] == pytest.approx(one[name][0], rel=1e-12)


def test_controls_hold_each_policy_sample(objective, rng):
    theta = rng.normal(scale=0.002, size=(1, 4, 4))
    u = objective.controls(theta)[0]
    policy = objective.dmp.rollout(theta[0], objective.sim.u0.ravel(), objective.goal)
    assert u.shape == ((objective.dmp.n_steps - 1) * objective.substeps, 4)
    np.testing.assert_array_equal(u[objective.substeps - 1 :: objective.substeps], policy[1:])
    np.testing.assert_array_equal(u[-1], objective.goal)


def test_divergence_penalty_ranks_last_and_stays_finite():
    total = np.array([1.0, 3.0, np.nan, 2.0])
    out = divergence_penalty(total, np.array([False, False, False, True]))
    np.testing.assert_array_equal(out[:2], [1.0, 3.0])
    assert out[2] == out[3] == 3.0 + 2.0 + 1.0
    assert divergence_penalty(np.array([np.nan]), np.array([True]))[0] == costs.COST_CAP


def test_policy_rate_must_fit_the_physics(objective):
    with pytest.raises(ValueError, match="whole multiple of the scene timestep"):
        Objective(objective.sim, DMP(4, 4, 0.3, 0.003), objective.poses, objective.goal)


@pytest.mark.slow
def test_bench_quick_reports_its_figures(capsys):
    from mcexp.studies import bench

    bench.main(["--quick", "--repeat", "1"])
    stdout = capsys.readouterr().out
    result = json.loads(stdout.strip().splitlines()[-1])
    # the printed ratios are the ratios of the printed rates, and every figure is in the text
    raw, project, seq = (result[f"{k}_steps_per_s"] for k in ("raw", "project", "sequential"))
    assert result["b_over_a"] == pytest.approx(project / raw)
    assert result["b_over_c"] == pytest.approx(project / seq)
    assert f"b/a = {project / raw:.3f}" in stdout
    assert f"b/c = {project / seq:.2f}" in stdout
    assert f"{raw:12,.0f} steps/s" in stdout and f"{seq:12,.0f} steps/s" in stdout
    assert f"R = 15, S = 20: {result['update_s']:.2f} s at 2.5 ms" in stdout
    assert f"{result['update_baseline_s']:.2f} s at 2 ms" in stdout
    assert result["update_ratio"] == pytest.approx(result["update_s"] / result["update_baseline_s"])
    assert f"ratio {result['update_ratio']:.3f}" in stdout
    assert 0 <= result["decided_after"] <= 1
    assert f"decided: {result['decided_after']:.1%}" in stdout
    assert result["threads"] == os.cpu_count() and result["quick"] is True
    assert result["proxy_over_sim"] == pytest.approx(result["proxy_eval_s"] / result["sim_eval_s"])
    assert f"d/e = {result['proxy_over_sim']:.3f}" in stdout
    # with one round, the paired ratios are the ratios of the best times
    assert result["repeat"] == 1
    assert result["b_over_a_paired"] == pytest.approx(result["b_over_a"])
    assert result["b_over_c_paired"] == pytest.approx(result["b_over_c"])
    assert result["update_ratio_paired"] == pytest.approx(result["update_ratio"])
    assert f"median of 1: b/a = {result['b_over_a_paired']:.3f}" in stdout


def test_a_paired_ratio_is_the_median_of_each_rounds_ratio():
    from mcexp.studies.bench import paired_ratio

    # the best times pair round 1's 2.0 with round 3's 3.5 (2 / 3.5 = 0.57); the rounds'
    # own ratios are 0.5, 0.5 (round 2 slow for both, a load) and 0.86
    times = np.array([[2.0, 4.0], [5.0, 10.0], [3.0, 3.5]])
    assert times[:, 0].min() / times[:, 1].min() == pytest.approx(2 / 3.5)
    assert paired_ratio(times, 0, 1) == pytest.approx(0.5)
    assert paired_ratio(times, 1, 0) == pytest.approx(2.0)
