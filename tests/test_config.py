"""The config's schemas are their classes', each value is checked in one place, and a job that
the machine's memory cannot hold is refused before anything is simulated."""

import dataclasses
import inspect
from pathlib import Path

import numpy as np
import pytest
import yaml
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from mcexp.core import optim
from mcexp.core.costs import CostParams
from mcexp.core.dmp import DMP
from mcexp.core.errors import ParamError
from mcexp.core.params import SceneParams
from mcexp.core.uncertainty import PoseUncertainty
from mcexp.core.world import WorldRanges
from mcexp.experiment import app, config, memory
from mcexp.experiment.app import CONF_DIR, precheck
from mcexp.experiment.config import ConfigError, validate
from mcexp.experiment.job import make_optimizer
from mcexp.sim.success import SuccessCriteria


def compose_cfg(overrides):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=overrides)


def keyword_defaults(cls) -> dict:
    """The keyword options of ``cls.__init__`` and their defaults, read off its signature."""
    return {
        p.name: p.default
        for p in inspect.signature(cls.__init__).parameters.values()
        if p.kind is p.KEYWORD_ONLY
    }


def schema_defaults(schema) -> dict:
    return OmegaConf.to_container(OmegaConf.structured(schema))


@pytest.mark.parametrize("name", sorted(optim.OPTIMIZERS))
def test_each_optimizer_schema_is_its_class_signature(name):
    cls = optim.OPTIMIZERS[name]
    options = schema_defaults(config.OPTIMIZER_SCHEMAS[name])
    assert options.pop("_target_") == f"mcexp.core.optim.{cls.__name__}"
    assert options.pop("sigma") == config.SIGMA  # the config's own: m of control motion
    assert options == keyword_defaults(cls)  # a mapping default compares equal to its dict
    # and the object a default config builds is the class's default object
    # base: the class's defaults (robust's R and updates are specialised, test_app)
    cfg = compose_cfg(["+task=pih", f"optimizer={name}", "method=base"])
    dmp = config.policy_dmp(cfg)
    built = make_optimizer(cfg, dmp)
    plain = cls(built.mean, built.sigma, elitist=True) if name == "pibb" else cls(built.mean, 0.1)
    for key in keyword_defaults(cls):
        assert getattr(built, key) == getattr(plain, key), key


def test_the_policy_schema_is_the_dmps():
    schema = schema_defaults(config.PolicyConfig)
    own = {k: schema.pop(k) for k in ("n_basis", "duration", "dt")}  # no DMP default
    assert schema == keyword_defaults(DMP)  # alpha, width
    dmp = config.policy_dmp(OmegaConf.structured(config.Config))
    ref = DMP(4, own["n_basis"], own["duration"], own["dt"])
    for key in ("n_dims", "n_basis", "duration", "dt", "alpha", "width"):
        assert getattr(dmp, key) == getattr(ref, key)
    np.testing.assert_array_equal(dmp.mode_peaks(), ref.mode_peaks())


def test_the_scene_cost_eval_camera_and_world_schemas_give_their_classes_defaults():
    cfg = OmegaConf.structured(config.Config)
    cfg.task = OmegaConf.merge(config.TaskConfig, {"name": "pih"})
    assert config.scene_params(cfg) == SceneParams()
    assert config.cost_params(cfg) == CostParams(mu=SceneParams.mu)
    assert config.criteria(cfg) == SuccessCriteria()
    assert config.pose_uncertainty(cfg) == PoseUncertainty()
    assert config.world_ranges(cfg) == WorldRanges()
    # field by field: every dataclass field is a key with the class's default
    for schema, cls in (
        (config.WorldConfig, WorldRanges),
        (config.UncertaintyConfig, PoseUncertainty),
        (config.EvalConfig, SuccessCriteria),
    ):
        values = schema_defaults(schema)
        for f in dataclasses.fields(cls):
            assert values[f.name] == f.default, (schema.__name__, f.name)
    task = {**schema_defaults(config.TaskConfig), **schema_defaults(config.PhysicsConfig)}
    for f in dataclasses.fields(SceneParams):
        assert task[f.name] == f.default, f.name


GROUP_SCHEMAS = {
    "physics": config.PhysicsConfig,
    "method": config.MethodConfig,
    "budget": config.BudgetConfig,
    "policy": config.PolicyConfig,
    "cost": config.CostConfig,
    "uncertainty": config.UncertaintyConfig,
    "eval": config.EvalConfig,
    "world": config.WorldConfig,
}
SNAPSHOTS = {"physics/uncalibrated.yaml"}
"""Options that pin earlier values by value (the scene before the calibration study), so that a
later change of a default does not move them: they may repeat the current defaults."""


def group_files():
    for group in (*GROUP_SCHEMAS, "optimizer"):
        for path in sorted((CONF_DIR / group).glob("*.yaml")):
            yield f"{group}/{path.name}"


@pytest.mark.parametrize("name", list(group_files()))
def test_group_files_hold_only_what_differs_from_their_schema(name):
    group, stem = name.split("/")[0], name.split("/")[1].removesuffix(".yaml")
    text = (CONF_DIR / name).read_text()
    assert text.startswith("#"), "a comment says what the option is and where its defaults live"
    data = yaml.safe_load(text) or {}
    data.pop("defaults", None)
    if name in SNAPSHOTS:
        return
    if group == "optimizer":
        schema = schema_defaults(config.OPTIMIZER_SCHEMAS[stem])
    elif name == "method/spiral.yaml":  # MethodConfig with the spiral's rule
        schema = schema_defaults(config.SpiralMethodConfig)
    else:
        schema = schema_defaults(GROUP_SCHEMAS[group])
    same = [k for k, v in data.items() if schema[k] == v]
    assert not same, f"{name} repeats its schema's defaults: {same}"


def test_the_main_config_sets_only_groups_and_hydra():
    data = yaml.safe_load((CONF_DIR / "config.yaml").read_text())
    assert set(data) == {"defaults", "hydra"}  # seed and study: Config's defaults


OPTION_VALUES = {
    "pibb": {
        "popsize": 7,
        "eliteness": 3.0,
        "covariance_decay": 0.5,
        "adapt_covariance": True,
        "adaptation_rate": 0.3,
        "sigma_floor": 1e-4,
        "elitist": False,  # pibb.yaml sets it true
        "reuse": 2,
    },
    "cmaes": {"popsize": 7, "options": {"CMA_elitist": True, "tolx": 1e-6}},
}


@pytest.mark.parametrize("name", sorted(optim.OPTIMIZERS))
def test_every_optimizer_option_is_settable_from_the_config(name):
    values = OPTION_VALUES[name]
    assert set(values) == set(keyword_defaults(optim.OPTIMIZERS[name]))  # all of them
    overrides = []
    for key, value in values.items():  # a dict option's keys are added (+), not overridden
        items = value.items() if isinstance(value, dict) else [(None, value)]
        overrides += [
            f"+optimizer.{key}.{k}={v}" if k else f"optimizer.{key}={v}" for k, v in items
        ]
    cfg = compose_cfg(["+task=pih", f"optimizer={name}", *overrides])
    validate(cfg)
    opt = make_optimizer(cfg, config.policy_dmp(cfg))
    for key, value in values.items():
        assert getattr(opt, key) == value, key


@pytest.mark.parametrize(
    ("override", "build"),
    [
        ("optimizer.reuse=14", lambda: optim.PIBB(np.zeros(32), 0.005, reuse=14)),
        ("optimizer.eliteness=-2", lambda: optim.PIBB(np.zeros(32), 0.005, eliteness=-2.0)),
        ("optimizer.popsize=1", lambda: optim.PIBB(np.zeros(32), 0.005, popsize=1)),
        ("policy.n_basis=0", lambda: DMP(4, 0, 2.0, 0.01)),
        ("policy.dt=-0.01", lambda: DMP(4, 8, 2.0, -0.01)),
    ],
)
def test_a_value_is_checked_by_its_class_and_named_by_its_key(override, build):
    """The config does not repeat a class's check: its message is the class's own, under the
    key's group."""
    with pytest.raises(ParamError) as own:
        build()
    with pytest.raises(ConfigError) as err:
        validate(compose_cfg(["+task=pih", "method=base", override]))  # R = 15, the class's
    assert str(err.value) == f"{override.split('.')[0]}.{own.value}"


def test_non_finite_values_stop_the_app_in_one_line(capsys):
    for override in ("task.mu_hole=inf", "optimizer.adaptation_rate=nan"):
        with pytest.raises(SystemExit) as exit_:
            app.main(["+task=pih", override])
        assert exit_.value.code == 2
        lines = capsys.readouterr().err.strip().splitlines()
        key = override.split("=")[0]
        assert len(lines) == 1 and lines[0].startswith(f"mcexp: error: {key}=")
        assert "must be a finite number (not nan or inf)" in lines[0]


def batch_bytes(traj, names=None) -> int:
    """The memory a trajectory's arrays hold (``names`` alone, if given): each underlying
    buffer once (views share it)."""
    roots = {}
    for name, value in vars(traj).items():
        if names is not None and name not in names:
            continue
        while isinstance(value, np.ndarray) and value.base is not None:
            value = value.base
        if isinstance(value, np.ndarray):
            roots[id(value)] = value.nbytes
    return sum(roots.values())


def estimated(cfg, params) -> dict[str, int]:
    p = cfg.policy
    arrays = memory.largest_arrays(
        popsize=cfg.optimizer.popsize,
        scenarios=1 if cfg.method.name == "base" else cfg.method.scenarios,
        trials=cfg.eval.trials,
        steps=round(p.duration / p.dt) * round(p.dt / params.timestep),
        weights=4 * p.n_basis,
        duration=p.duration,
        proxy=cfg.world.name == "proxy",
    )
    return {a.name: a.nbytes for a in arrays} | {"peak": memory.peak_bytes(arrays)}


def test_the_counted_records_are_a_real_jobs_arrays():
    """A tiny job's real batches, by ``nbytes``: a training batch holds ROLLOUT_FLOATS
    numbers per rollout and step (within 1 %: the per-rollout flags and poses aside), a judged
    test batch DERIVED_FLOATS more (within 10 %)."""
    from mcexp.experiment.evaluate import evaluate_trials, trial_poses
    from mcexp.experiment.job import build
    from mcexp.experiment.objective import Objective
    from mcexp.sim.rollout import Simulator

    cfg = compose_cfg(["+task=pih", "+experiment=smoke"])
    params = validate(cfg)
    setup = build(cfg, params)
    with Simulator(setup.scene, nthread=1) as sim:
        train = Objective(sim, setup.dmp, setup.poses, setup.goal, params=setup.cost)
        r = cfg.optimizer.popsize
        batch = train.evaluate(np.zeros((r + 1, *setup.dmp.shape))).trajectories
        poses = trial_poses([0, 0], config.pose_uncertainty(cfg), params, cfg.eval.trials)
        test = Objective(sim, setup.dmp, poses, setup.goal, params=setup.cost)
        judged = evaluate_trials(test, np.zeros(setup.dmp.shape))[1]
    rollouts, steps = batch.state.shape[:2]
    record = rollouts * steps * sum(memory.ROLLOUT_FLOATS.values()) * 8
    assert rollouts == (r + 1) * cfg.method.scenarios
    assert 0.99 <= record / batch_bytes(batch) <= 1.0
    kept = {"state", "sensordata", "controls", "time", "fixture", "diverged"}
    derived = batch_bytes(judged) - batch_bytes(judged, kept)
    per_step = derived / (judged.state.shape[0] * judged.state.shape[1] * 8)
    assert memory.DERIVED_FLOATS == pytest.approx(per_step, rel=0.1)


def test_the_estimate_is_the_peak_of_a_real_jobs_arrays():
    """The estimate of each phase against the peak of what a real job's allocations hold
    (``tracemalloc``, which sees NumPy's and MuJoCo's arrays): within [0.85, 1.15]."""
    import tracemalloc

    from mcexp.experiment.job import build, evaluate_trained, make_optimizer
    from mcexp.experiment.objective import Objective
    from mcexp.experiment.train import TrainState, train
    from mcexp.sim.rollout import Simulator

    sizes = ["optimizer.popsize=12", "method.scenarios=6", "policy.duration=0.8"]
    cfg = compose_cfg(["+task=pih", *sizes, "eval.trials=60", "world=proxy"])
    params = validate(cfg)
    est = estimated(cfg, params)
    setup = build(cfg, params)
    with Simulator(setup.scene, nthread=1) as sim:
        objective = Objective(sim, setup.dmp, setup.poses, setup.goal, params=setup.cost)
        state = TrainState(make_optimizer(cfg, setup.dmp), np.random.default_rng(0))
        tracemalloc.start()
        try:
            held = tracemalloc.get_traced_memory()[0]
            train(objective, state, updates=2, progress=False)
            training = tracemalloc.get_traced_memory()[1] - held
            tracemalloc.reset_peak()
            held = tracemalloc.get_traced_memory()[0]
            theta = state.best_theta.reshape(setup.dmp.shape)
            evaluate_trained(cfg, setup, sim, theta, Path("."), 1)
            testing = tracemalloc.get_traced_memory()[1] - held
        finally:
            tracemalloc.stop()
    assert 0.85 <= (est["training rollouts"] + est["policy samples"]) / training <= 1.15
    assert 0.85 <= (est["test rollouts"] + est["video frames"]) / testing <= 1.15


@pytest.mark.parametrize("task", ["pih", "mmpih", "thin"])
def test_the_rollout_record_sizes_are_the_compiled_scenes(task):
    import mujoco

    from mcexp.sim.scene import build_scene

    model = build_scene(task).model
    state = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    assert memory.ROLLOUT_FLOATS == {
        "state": state,
        "sensordata": model.nsensordata,
        "controls": model.nu,
    }


def test_a_job_larger_than_the_memory_is_refused_in_one_line(monkeypatch):
    cfg = compose_cfg(["+task=pih", "+experiment=smoke"])
    params = validate(cfg)
    need = estimated(cfg, params)["peak"]
    config.check_memory(cfg, params, available=need)  # just fits
    with pytest.raises(ConfigError) as err:
        config.check_memory(cfg, params, available=need - 1)
    message = str(err.value)
    assert "\n" not in message and "optimizer.popsize=4, method.scenarios=2" in message
    assert "training rollouts" in message and "accepted: smaller values" in message
    # through validate and the app, with the machine's memory figure made small
    monkeypatch.setattr(config, "available_memory", lambda: 10 * 2**20)
    with pytest.raises(ConfigError) as err:
        precheck(["+task=pih"])
    message = str(err.value)
    popsize = compose_cfg(["+task=pih"]).optimizer.popsize  # the default method's R
    assert message.startswith(f"optimizer.popsize={popsize}, method.scenarios=20, policy.duration")
    assert "more than the 0.00977 GiB available" in message
    precheck(["+task=pih", "+experiment=smoke"])  # a small job still fits


def test_the_available_memory_is_read_from_the_system(tmp_path):
    free = memory.available_memory()
    total = next(
        int(line.split()[1]) * 1024
        for line in open("/proc/meminfo")
        if line.startswith("MemTotal:")
    )
    assert free is not None and 0 < free <= total
    (tmp_path / "memory.max").write_text("1000\n")
    (tmp_path / "memory.current").write_text("400\n")
    assert memory._cgroup_left(tmp_path) == 600
    (tmp_path / "memory.max").write_text("max\n")
    assert memory._cgroup_left(tmp_path) is None
    assert memory._cgroup_left(tmp_path / "absent") is None


def test_the_tip_cost_takes_its_tips_and_capture_from_the_tasks_geometry():
    from mcexp.experiment.config import compose_config, cost_params

    mm = cost_params(compose_config(["+task=mmpih"]))  # cost=tip, the default
    drop = 0.5 + 0.05 / 2  # the calibrated peg below half the grasp's height
    assert mm.terminal_space == "tip"
    np.testing.assert_allclose(mm.tips, [(-0.06, -drop), (0.06, -drop)], atol=1e-12)
    chamfer = 0.192 * 0.078
    assert mm.capture == pytest.approx((2 * chamfer + 0.001) ** 2 / 1e-6)
    flat = cost_params(compose_config(["+task=pih", "cost.saturate=false"]))
    assert flat.capture is None and np.allclose(flat.tips, [(0.0, -drop)])
    paper = cost_params(compose_config(["+task=pih", "cost=paper"]))
    assert paper.terminal_space == "pose" and paper.tips == () and paper.capture is None
    with pytest.raises(ConfigError, match=r"cost.terminal='grasp': must be one of pose, tip"):
        cost_params(compose_config(["+task=pih", "cost.terminal=grasp"]))
