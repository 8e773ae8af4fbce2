"""The training-free methods: the spiral search's geometry against its closed form, and the
straight and spiral jobs' folders (paired with the trained jobs' trials, read back, replayed,
reported and compared)."""

import math

import numpy as np
import pandas as pd
import pytest
from conftest import TINY, mcexp_command, mcexp_sweep
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from mcexp.core.dmp import DMP
from mcexp.core.spiral import (
    SetPoints,
    Spiral,
    SpiralRule,
    spiral_for,
    spiral_path,
    spiral_setpoints,
)
from mcexp.core.uncertainty import PoseUncertainty
from mcexp.experiment import app, config
from mcexp.experiment.app import CONF_DIR
from mcexp.experiment.config import ConfigError, validate
from mcexp.experiment.evaluate import evaluate_trials, trial_poses
from mcexp.experiment.job import CURVE, run_job
from mcexp.experiment.jobfolder import (
    JobResult,
    load_policy,
    read_curve,
    read_metrics,
    read_policy,
    read_trials,
)
from mcexp.experiment.objective import Objective
from mcexp.experiment.replay import replay
from mcexp.experiment.result import Policy
from mcexp.sim.rollout import Simulator
from mcexp.sim.scene import TASKS, build_scene


def compose_cfg(overrides):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=overrides)


# ---------------------------------------------------------------------------- geometry

SPIRAL = Spiral(pitch=0.02, radius=0.064, push=0.0075, drop=0.0275, descent=0.25, search=0.5)
"""3.2 turns of 20 mm out to 64 mm."""


def tau_at(phi: float, spiral: Spiral = SPIRAL) -> float:
    """The search's time fraction where the spiral's angle is ``phi`` (bisection: φ rises)."""
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if spiral_path(spiral, mid)[1] < phi else (lo, mid)
    return 0.5 * (lo + hi)


def test_the_rule_makes_the_declared_numbers_from_the_scene_and_the_camera():
    p, camera = TASKS["pih"], PoseUncertainty()
    s = spiral_for(SpiralRule(), camera, p)
    # the chamfer's capture: the mouth (bore plus a chamfer leg each side) less the peg
    mouth = p.hole_width + 2 * p.chamfer_ratio * p.peg_width
    assert s.pitch == pytest.approx(mouth - p.peg_width)
    # 2 σ of the entrance's sideways offset h sin θ + ε σx, θ ~ N(0, σθ²), by sampling
    rng = np.random.default_rng(3)
    h = p.tip_drop - p.insertion_depth
    theta = rng.normal(0.0, math.radians(camera.sigma_theta_deg), 400_000)
    lateral = h * np.sin(theta) + camera.sigma_xy * rng.normal(size=theta.size)
    assert s.radius == pytest.approx(2 * lateral.std(), rel=5e-3)
    assert s.turns == pytest.approx(s.radius / s.pitch)
    # half of what the grasp's friction holds: 2 k_c push = (2 μ k_c squeeze) / 2
    assert 2 * p.kc * s.push == pytest.approx(0.5 * 2 * p.mu * p.kc * p.squeeze)
    assert s.drop == pytest.approx(p.start_gap + s.push)
    # the entrance frame: the camera's rotation moves the entrance by nothing
    flat = spiral_for(SpiralRule(), PoseUncertainty(frame="entrance"), p)
    assert flat.radius == pytest.approx(2 * camera.sigma_xy)


def test_the_spiral_is_archimedean_from_the_estimate_to_its_outer_radius():
    tau = np.linspace(0.0, 1.0, 501)
    r, phi = spiral_path(SPIRAL, tau)
    assert r[0] == 0 and phi[0] == 0
    np.testing.assert_allclose(r, SPIRAL.pitch * phi / (2 * np.pi), rtol=1e-12)
    assert r[-1] == pytest.approx(SPIRAL.radius) and phi[-1] == pytest.approx(2 * np.pi * 3.2)
    assert np.all(np.diff(phi) > 0)  # outward, never back
    # the radius grows by the pitch every turn, wherever the turn starts
    for start in (0.3, 1.0, 5.0, 11.0):
        a, b = tau_at(start), tau_at(start + 2 * np.pi)
        assert spiral_path(SPIRAL, b)[0] - spiral_path(SPIRAL, a)[0] == pytest.approx(
            SPIRAL.pitch, rel=1e-9
        )


def test_the_spiral_keeps_an_even_speed_along_its_path():
    """The face-plane spiral's arc length (summed on a fine grid) follows the quintic of the
    search's time, as the declared speed says (up to the arc ≈ pφ²/4π of the first turn)."""
    tau = np.linspace(0.0, 1.0, 20_001)
    r, phi = spiral_path(SPIRAL, tau)
    arc = np.r_[0.0, np.cumsum(np.hypot(np.diff(r * np.cos(phi)), np.diff(r * np.sin(phi))))]
    w = tau**3 * (10 - 15 * tau + 6 * tau**2)
    later = tau > 0.4  # past the first turn
    np.testing.assert_allclose(arc[later] / arc[-1], w[later], atol=0.01)


@pytest.fixture(scope="module")
def pih_spiral():
    """The default rule's set points on pih 0.128 at the policy's times, with the scene."""
    scene = build_scene("pih", chamfer_ratio=0.128)
    spiral = spiral_for(SpiralRule(), PoseUncertainty(), scene.params)
    u0 = scene.grasp_controls(scene.start_pose()).ravel()  # the settled grasp's set points
    goal = scene.insertion_goal().ravel()
    times = DMP(4, 8, 2.0, 0.01).times
    return scene, spiral, u0, goal, times, spiral_setpoints(spiral, u0, goal, times)


def test_the_set_points_start_at_u0_push_down_spiral_together_and_end_at_the_goal(pih_spiral):
    scene, spiral, u0, goal, t, u = pih_spiral
    p = scene.params
    assert u.shape == (201, 4)
    np.testing.assert_array_equal(u[0], u0)
    np.testing.assert_array_equal(u[-1], goal)
    lateral, vertical = u[:, [0, 2]] - u0[[0, 2]], u[:, [1, 3]] - u0[[1, 3]]
    np.testing.assert_allclose(lateral[:, 0], lateral[:, 1], atol=1e-15)  # the pads together
    np.testing.assert_allclose(vertical[:, 0], vertical[:, 1], atol=1e-15)  # no tilt
    assert np.all(np.diff(vertical[:, 0]) <= 1e-15)  # it only ever pushes down
    search = (t > 0.5) & (t <= 1.5)
    # the search height: push below the set points that hold the tips on the fixture's top
    touching = scene.grasp_controls(np.array([0.0, p.tip_drop + p.chamfer, 0.0])).ravel()
    height = np.broadcast_to(touching[[1, 3]] - spiral.push, (search.sum(), 2))
    np.testing.assert_allclose(u[search][:, [1, 3]], height, atol=1e-12)
    assert np.all(lateral[t <= 0.5] == 0)
    r, phi = spiral_path(spiral, (t[search] - 0.5) / 1.0)
    np.testing.assert_allclose(lateral[search, 0], r * np.cos(phi), atol=1e-12)
    assert np.abs(lateral[:, 0]).max() <= spiral.radius + 1e-12
    assert np.abs(lateral[:, 0]).max() > 0.95 * spiral.radius  # it reaches the outer radius


def test_set_points_give_the_same_controls_for_any_weights_and_refuse_another_start(pih_spiral):
    _, _, u0, goal, _, u = pih_spiral
    policy = SetPoints(u, 0.01, n_basis=3)
    assert policy.shape == (4, 3) and policy.n_steps == 201 and policy.duration == pytest.approx(2)
    theta = np.random.default_rng(0).normal(size=(5, 4, 3))
    out = policy.rollout(theta, u0, goal)
    assert out.shape == (5, 201, 4) and all(np.array_equal(o, u) for o in out)
    with pytest.raises(ValueError, match="u0 differs from the set points' first row"):
        policy.rollout(theta, u0 + 1e-3, goal)
    with pytest.raises(ValueError, match="theta must have shape"):
        policy.rollout(np.zeros((4, 2)), u0, goal)


# ---------------------------------------------------------------------------- config


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("method.radius_sigmas=-1", "method.radius_sigmas=-1.0: must be >= 0 (standard devi"),
        ("method.pitch_captures=0", "method.pitch_captures=0.0: must be > 0 (capture widths)"),
        ("method.push_grip=1", "method.push_grip=1.0: must be in [0, 1) (of the grasp's fric"),
        ("method.descent=0", "method.descent=0.0: must be in (0, 1) (of the duration)"),
        ("method.search=0.8", "method.search=0.8: must be < 0.75 (1 - descent: the insertion"),
    ],
)
def test_a_bad_spiral_parameter_names_its_key_and_what_is_accepted(override, message, capsys):
    with pytest.raises(ConfigError) as err:
        validate(compose_cfg(["+task=pih", "method=spiral", override]))
    assert str(err.value).startswith(message) and "\n" not in str(err.value)
    with pytest.raises(SystemExit) as exit_:
        app.main(["+task=pih", "method=spiral", override])
    assert exit_.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"mcexp: error: {message}")


def test_the_spiral_schema_is_its_rule_and_other_methods_refuse_its_keys():
    values = schema_defaults(config.SpiralMethodConfig)
    assert values.pop("name") == "spiral"
    assert values.pop("scenarios") == config.MethodConfig.scenarios  # unused
    assert values == {k: getattr(SpiralRule(), k) for k in values} and len(values) == 5
    assert config.spiral_rule(compose_cfg(["+task=pih", "method=spiral"])) == SpiralRule()
    with pytest.raises(Exception, match="push_grip"):
        compose_cfg(["+task=pih", "method=robust", "method.push_grip=0.2"])
    with pytest.raises(ConfigError, match=r"method\.name='ppo2': must be one of 'base'"):
        validate(compose_cfg(["+task=pih", "method.name=ppo2"]))


def schema_defaults(schema) -> dict:
    return OmegaConf.to_container(OmegaConf.structured(schema))


# ---------------------------------------------------------------------------- jobs


@pytest.fixture(scope="module")
def sweep(tmp_path_factory):
    """The baselines sweep on pih 0.385, seed 0, beside a tiny trained base job of the same
    seed: ``(straight, spiral, base)`` folders, all at the tiny policy but the spiral (at the
    policy's 2 s)."""
    root = tmp_path_factory.mktemp("baselines")
    row = ["-m", "task.chamfer_ratio=0.385", "seed=0", "eval.trials=4"]
    tiny = [a for a in TINY if not a.startswith("eval.trials")]
    baselines = ["+task=pih", "+experiment=baselines", *row, f"hydra.sweep.dir={root}/sweep"]
    (straight,) = mcexp_sweep([*baselines, "method=straight", *tiny])
    (spiral,) = mcexp_sweep([*baselines, "method=spiral"])
    (base,) = mcexp_sweep(["+task=pih", *row, "method=base", *tiny, f"hydra.sweep.dir={root}/t1"])
    return straight, spiral, base


def test_a_straight_job_is_the_untrained_dmp_on_the_paired_trials(sweep):
    straight, _, base = sweep
    trials = read_trials(straight)
    cfg = compose_cfg(["+task=pih", "method=straight", "task.chamfer_ratio=0.385", *TINY[3:5]])
    scene = build_scene(config.scene_params(cfg))
    poses = trial_poses([2024, 0], PoseUncertainty(), scene.params, 4)
    with Simulator(scene) as sim:
        test = Objective(
            sim, config.policy_dmp(cfg), poses, scene.insertion_goal().ravel(),
            params=config.cost_params(cfg),
        )  # fmt: skip
        rows = pd.DataFrame(evaluate_trials(test, np.zeros((4, 2)))[0])
    pd.testing.assert_frame_equal(trials.drop(columns="straight_success"), rows)
    assert (trials["straight_success"] == trials["success"]).all()
    # the same trials as a trained job of that seed: its straight insertion is this job
    paired = read_trials(base)
    assert list(paired.columns) == list(trials.columns)
    pd.testing.assert_frame_equal(paired[["dx_mm", "dy_mm", "dtheta_deg"]], rows.iloc[:, 1:4])
    assert (paired["straight_success"] == trials["success"]).all()
    m = read_metrics(straight)
    assert (m.identity.method, m.identity.optimizer, m.identity.study) == (
        "straight",
        "none",
        "baselines",
    )
    assert m.training.updates == 0 and m.training.rollouts_simulated == 4
    assert m.setting.scenarios == 0 and m.setting.exploration_mm is None
    assert m.evaluation.success == m.evaluation.success_straight == int(trials["success"].sum())
    curve = read_curve(straight)
    assert curve.empty and list(curve.columns) == list(CURVE) == list(read_curve(base).columns)
    policy = read_policy(straight)
    assert not policy.theta.any() and policy.incumbents is None and policy.controls is None


def test_a_spiral_job_stores_its_set_points_reads_back_and_replays(sweep, tmp_path):
    _, spiral, _ = sweep
    result = JobResult.read(spiral)
    assert result.metrics.identity.method == "spiral" and result.curve.empty
    dmp, theta, u0, goal = load_policy(spiral)
    assert isinstance(dmp, SetPoints) and not theta.any()
    scene = TASKS["pih"].with_(chamfer_ratio=0.385)
    expected = spiral_setpoints(
        spiral_for(SpiralRule(), PoseUncertainty(), scene), u0, goal, DMP(4, 2, 2.0, 0.01).times
    )
    np.testing.assert_array_equal(dmp.controls, expected)
    np.testing.assert_array_equal(dmp.rollout(theta, u0, goal), expected)
    # a replay re-simulates the stored set points and renders them
    video = tmp_path / "spiral.gif"
    done = replay(spiral, 1, video)
    assert done["agree"] == done["trials"] == 4 and video.stat().st_size > 100
    assert done["success"] == result.metrics.evaluation.success
    # the trials' costs: regularisation 0, so they are the rollouts' own
    assert np.isfinite(result.trials["cost"]).all()


def test_report_and_compare_read_folders_without_training(sweep, tmp_path):
    straight = sweep[0]
    out = mcexp_command(["report", str(straight.parent), "--out", str(tmp_path / "report")])
    assert "jobs: 2" in out
    jobs = pd.read_csv(tmp_path / "report" / "jobs.csv")
    assert set(jobs["method"]) == {"straight", "spiral"} and set(jobs["updates"]) == {0}
    assert not (tmp_path / "report" / "figures" / "curves").exists()  # nothing to draw
    text = mcexp_command(["compare", str(straight.parent), str(straight.parent)])
    assert "2 paired jobs" in text
    assert "spiral" in text and "straight" in text


def test_policies_read_with_and_without_set_points():
    u = np.zeros((3, 4))
    kw = dict(u0=np.zeros(4), uT=np.zeros(4), n_dims=4, n_basis=2, duration=0.02, dt=0.01)
    kw |= dict(alpha=25.0, width=0.75)
    plain = Policy(theta=np.zeros((4, 2)), **kw)
    assert "controls" not in plain.to_arrays() and isinstance(plain.dmp(), DMP)
    again = Policy.from_arrays(Policy(theta=np.zeros((4, 2)), controls=u, **kw).to_arrays())
    assert isinstance(again.dmp(), SetPoints)
    np.testing.assert_array_equal(again.controls, u)
    assert Policy.from_arrays(plain.to_arrays()).controls is None


@pytest.mark.parametrize(
    ("method", "overrides"),
    [
        ("spiral", ["+task=mmpih", "world=proxy"]),
        ("straight", ["+task=mmpih", "physics=uncalibrated", "world=proxy"]),
        ("spiral", ["+task=thin", "physics=uncalibrated"]),
    ],
)
def test_untrained_methods_run_on_any_task_physics_and_world(method, overrides, tmp_path):
    cfg = compose_cfg([*overrides, f"method={method}", "eval.trials=2", "policy.duration=0.5"])
    metrics = run_job(cfg, tmp_path / "job")
    assert metrics.training.updates == 0
    proxy = cfg.world.name == "proxy"
    assert metrics.training.rollouts_simulated == 2 * (2 if proxy else 1)
    assert (metrics.evaluation.success_proxy is not None) == proxy
    assert replay(tmp_path / "job", video=False)["agree"] == 2
