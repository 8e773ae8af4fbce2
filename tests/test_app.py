"""The Hydra app: configs, a tiny sweep on every launcher, resumption, bad input."""

import json
import logging
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from conftest import mcexp_app, mcexp_command, mcexp_sweep
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from mcexp.core.dmp import DMP
from mcexp.experiment import checkpoint
from mcexp.experiment import job as job_module
from mcexp.experiment.app import main as app_main
from mcexp.experiment.app import precheck
from mcexp.experiment.config import (
    CONF_DIR,
    ConfigError,
    cost_params,
    criteria,
    optimizer_name,
    scene_params,
    validate,
)
from mcexp.experiment.job import make_optimizer, run_job
from mcexp.experiment.train import Interrupted, train
from mcexp.sim.rollout import Simulator
from mcexp.sim.scene import SceneParams, build_scene

ROOT = Path(__file__).resolve().parents[1]
TASKS = sorted(p.stem for p in (CONF_DIR / "task").glob("*.yaml"))
GROUPS = {
    g: sorted(p.stem for p in (CONF_DIR / g).glob("*.yaml"))
    for g in ("physics", "method", "optimizer", "budget", "policy", "cost", "uncertainty", "eval")
}
VOLATILE = {"wall_s", "threads", "finished_at"}


def compose_cfg(overrides):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=overrides)


@pytest.mark.parametrize(("group", "option"), [(g, o) for g, opts in GROUPS.items() for o in opts])
def test_every_group_option_composes_and_instantiates(group, option):
    extra = ["world=proxy"] if (group, option) == ("method", "robust_dr") else []
    cfg = compose_cfg(["+task=pih", f"{group}={option}", *extra])
    validate(cfg)
    cost_params(cfg), criteria(cfg)
    dmp = DMP(4, cfg.policy.n_basis, cfg.policy.duration, cfg.policy.dt, alpha=cfg.policy.alpha)
    opt = make_optimizer(cfg, dmp)  # the group's _target_ with its own options
    assert (
        type(opt).__name__.lower() == optimizer_name(cfg) and opt.popsize == cfg.optimizer.popsize
    )
    np.testing.assert_array_equal(opt.mean, np.zeros(dmp.n_weights))
    if optimizer_name(cfg) == "pibb":
        assert opt.eliteness == cfg.optimizer.eliteness and opt.elitist == cfg.optimizer.elitist
        # each weight explores sigma / its basis's peak (m of control per standard deviation)
        np.testing.assert_allclose(
            np.sqrt(np.diag(opt.covariance)), np.tile(cfg.optimizer.sigma / dmp.mode_peaks(), 4)
        )


@pytest.mark.parametrize("task", TASKS)
def test_every_task_file_composes_to_the_scene_of_its_name(task):
    """A task is declared once: its file holds what differs from the defaults, and the
    composed config gives the scene's own task, field for field."""
    from mcexp.sim.scene import TASKS as SCENE_TASKS

    assert scene_params(compose_cfg([f"+task={task}"])) == SCENE_TASKS[task]
    text = yaml.safe_load((CONF_DIR / "task" / f"{task}.yaml").read_text())["task"]
    defaults = SCENE_TASKS["pih"]
    same = [k for k, v in text.items() if k != "name" and getattr(defaults, k) == v]
    assert task == "pih" or not same, f"{task}.yaml repeats defaults: {same}"


def test_the_table1_sweeps_are_the_papers_rows():
    from mcexp.core.paper import TABLE1_ROWS

    rows = []
    for task in ("pih", "mmpih"):
        params = yaml.safe_load((CONF_DIR / "task" / f"{task}.yaml").read_text())["hydra"]
        ratios = str(params["sweeper"]["params"]["task.chamfer_ratio"]).split(",")
        rows += [(task, float(r)) for r in ratios]
    assert tuple(rows) == TABLE1_ROWS


@pytest.mark.parametrize("task", TASKS)
def test_every_task_config_builds_a_scene_that_settles(task):
    """Shared invariants over every task file: a scene, a settled finite start, names."""
    cfg = compose_cfg([f"+task={task}"])
    assert cfg.task.name == task
    scene = build_scene(scene_params(cfg))
    with Simulator(scene, nthread=1) as sim:
        traj = sim.rollout(np.tile(sim.u0.ravel(), (1, 50, 1)), scene.nominal_pose())
    assert np.all(np.isfinite(traj.z)) and not traj.diverged.any()
    assert scene.actuators == ["pad1_x", "pad1_z", "pad2_x", "pad2_z"]


def test_public_keys_exist_with_their_defaults():
    from mcexp.experiment import config

    cfg = compose_cfg(["+task=pih"])
    assert cfg.optimizer.popsize == 7 and cfg.eval.trials == 20  # robust's R (specialised)
    assert cfg.uncertainty.sigma_xy == pytest.approx(0.34e-3)
    assert cfg.uncertainty.sigma_theta_deg == pytest.approx(3.63)
    # each public key holds the value its group file (read here with plain YAML) gives it,
    # else its schema's default (where the class declares it: SceneParams for the task)
    files = {
        "task": (CONF_DIR / "task" / "pih.yaml", SceneParams),
        "method": (CONF_DIR / "method" / "robust.yaml", config.MethodConfig),
        "optimizer": (CONF_DIR / "optimizer" / "pibb.yaml", config.PIBBConfig),
        "budget": (CONF_DIR / "budget" / "fixed.yaml", config.BudgetConfig),
        "eval": (CONF_DIR / "eval" / "default.yaml", config.EvalConfig),
        "": (CONF_DIR / "config.yaml", config.Config),
    }
    assert cfg.cost.terminal == "tip" and cfg.cost.saturate  # the default cost=tip
    for key in (
        "task.chamfer_ratio",
        "task.mu",
        "task.mu_hole",
        "method.scenarios",
        "optimizer.popsize",
        "optimizer.elitist",
        "optimizer.eliteness",
        "budget.updates",
        "budget.patience",
        "optimizer.sigma",
        "eval.seed",
        "seed",
    ):
        group, _, leaf = key.rpartition(".")
        path, schema = files[group]
        data = yaml.safe_load(path.read_text()) or {}
        data = data.get("task", {}) if group == "task" else data
        # the default method (robust) with pibb and fixed: its specialisation file wins
        special = yaml.safe_load((CONF_DIR / SPECIAL / "robust_pibb_fixed.yaml").read_text())
        want = special.get(group, {}).get(leaf, data.get(leaf, getattr(schema, leaf)))
        assert OmegaConf.select(cfg, key) == want, key


SPECIAL = "method_optimizer_budget"


@pytest.mark.parametrize(
    "overrides, special",
    [
        (["+task=pih"], "robust_pibb_fixed"),
        (["+task=mmpih", "method=robust_dr", "world=proxy"], "robust_dr_pibb_fixed"),
        (["+task=pih", "method=base"], None),
        (["+task=pih", "optimizer=cmaes"], None),
        (["+task=pih", "budget=full"], None),
        (["+experiment=friction"], "robust_pibb_fixed"),
    ],
)
def test_robust_training_shape_is_specialised_by_method_optimizer_and_budget(overrides, special):
    """conf/method_optimizer_budget/<method>_<optimizer>_<budget>.yaml applies exactly for its
    three choices; every other combination keeps its groups' values (read with plain YAML)."""
    cfg = compose_cfg(overrides)
    choice = cfg.optimizer._target_.rsplit(".", 1)[-1].lower()
    optimizer = yaml.safe_load((CONF_DIR / "optimizer" / f"{choice}.yaml").read_text()) or {}
    budget_name = "full" if "budget=full" in overrides else "fixed"
    budget = yaml.safe_load((CONF_DIR / "budget" / f"{budget_name}.yaml").read_text()) or {}
    from mcexp.experiment import config

    schema = config.OPTIMIZER_SCHEMAS[choice if choice == "cmaes" else "pibb"]
    want = {
        "popsize": optimizer.get("popsize", schema.popsize),
        "updates": budget.get("updates", config.BudgetConfig.updates),
        "patience": budget.get("patience", config.BudgetConfig.patience),
    }
    if special is not None:
        data = yaml.safe_load((CONF_DIR / SPECIAL / f"{special}.yaml").read_text())
        want.update(data["optimizer"], **data["budget"])
    got = {
        "popsize": cfg.optimizer.popsize,
        "updates": cfg.budget.updates,
        "patience": cfg.budget.patience,
    }
    assert got == want
    if special is not None:  # the same 7,680 training rollouts as R = 15 in 24 updates
        assert (got["popsize"] + 1) * got["updates"] == 16 * 24


def test_command_line_values_win_over_the_specialisation():
    cfg = compose_cfg(["+task=pih", "optimizer.popsize=15", "budget.updates=24"])
    assert (cfg.optimizer.popsize, cfg.budget.updates) == (15, 24)


def mcexp(args, cwd, timeout=300, check=True):
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.run(
        [sys.executable, "-m", "mcexp", *args],
        cwd=cwd,
        env=env,
        text=True,
        capture_output=True,
        timeout=timeout,
        check=False,
    )
    if check and proc.returncode != 0:
        raise AssertionError(f"exit {proc.returncode}\n{proc.stderr[-3000:]}")
    return proc


def job_metrics(sweep: Path) -> dict:
    out = {}
    for metrics in sorted(sweep.glob("*/metrics.json")):
        job = metrics.parent
        for name in ("config.yaml", "policy.npz", "curve.csv", "trials.csv"):
            assert (job / name).exists(), f"{job.name} lacks {name}"
        data = json.loads(metrics.read_text())
        out[job.name] = {k: v for k, v in data.items() if k not in VOLATILE}
    return out


SMOKE = [
    "+task=pih",
    "+experiment=smoke",
    "task.chamfer_ratio=0.256",
    "method=base,robust",
    "seed=7",
]


@pytest.fixture(scope="module")
def basic_sweep(tmp_path_factory):
    """The smoke sweep run in this process by the basic launcher (conftest.mcexp_app)."""
    root = tmp_path_factory.mktemp("basic")
    mcexp_app([*SMOKE, "-m", f"hydra.sweep.dir={root / 'sweep'}"])
    return root / "sweep"


def test_tiny_sweep_writes_complete_job_folders(basic_sweep):
    metrics = job_metrics(basic_sweep)
    assert len(metrics) == 2
    for job, m in metrics.items():
        assert m["task"] == "pih" and m["chamfer_ratio"] == 0.256 and m["trials"] == 2
        trials = pd.read_csv(basic_sweep / job / "trials.csv")
        assert m["updates"] == 2 and m["success"] == int(trials["success"].sum())
        assert set(m["final_cost"]) == {
            "total",
            "terminal",
            "friction",
            "squeeze",
            "stability",
            "regularisation",
        }
        assert m["rollouts_simulated"] > 0 and m["versions"]["mujoco"]
    methods = sorted(m["method"] for m in metrics.values())
    assert methods == ["base", "robust"]
    with np.load(next(basic_sweep.glob("*/policy.npz")), allow_pickle=False) as data:
        assert data["theta"].shape == (4, 3)


def test_the_tests_sweep_runner_makes_the_apps_job_folders(basic_sweep, tmp_path):
    """conftest.mcexp_sweep, which builds the tiny results, gives the app's folders, files
    and numbers (the app's sweep in this process: basic_sweep)."""
    mcexp_sweep([*SMOKE, "-m", f"hydra.sweep.dir={tmp_path}"])
    assert job_metrics(tmp_path) == job_metrics(basic_sweep)
    for job in job_metrics(basic_sweep):
        for name in ("trials.csv", "curve.csv", "config.yaml"):
            assert (tmp_path / job / name).read_bytes() == (basic_sweep / job / name).read_bytes()


@pytest.mark.slow
@pytest.mark.parametrize("launcher", ["local_cores", "submitit_local"])
def test_every_launcher_gives_the_same_numbers(basic_sweep, tmp_path, launcher):
    sweep = tmp_path / "sweep"
    proc = mcexp([*SMOKE, "-m", f"hydra.sweep.dir={sweep}", f"hydra/launcher={launcher}"], tmp_path)
    assert job_metrics(sweep) == job_metrics(basic_sweep)
    # the sweep reports itself (mcexp.experiment.sweeplog) whichever launcher runs the jobs
    out = proc.stdout + proc.stderr
    summary = pd.read_csv(sweep / "summary.csv")
    assert sorted(summary["job"]) == ["method=base", "method=robust"]
    for row in summary.itertuples():
        m = json.loads((sweep / row.folder / "metrics.json").read_text())
        assert row.success == f"{m['success']}/{m['trials']}" and row.status == "done"
    assert "2/2 jobs done" in out and "the report: mcexp report" in out
    for name, folder in zip(summary["job"], summary["folder"], strict=True):
        # each job's own log names it on every line
        lines = (sweep / folder / "app.log").read_text().splitlines()
        assert lines and all(f"][{name}][" in line for line in lines if line.startswith("["))
        assert any("mcexp.sweep: start" in line for line in lines)
        assert any("mcexp.sweep: end (done)" in line for line in lines)


@pytest.mark.slow
def test_rerun_skips_complete_jobs(basic_sweep):
    stamps = {p: p.stat().st_mtime_ns for p in basic_sweep.glob("*/metrics.json")}
    out = mcexp_app([*SMOKE, "-m", f"hydra.sweep.dir={basic_sweep}"])
    assert {p: p.stat().st_mtime_ns for p in basic_sweep.glob("*/metrics.json")} == stamps
    assert out.count("complete: skipped") == 2


LONG = [
    "+task=pih",
    "+experiment=smoke",
    "policy.duration=1.0",
    "budget.updates=25",
    "budget.tol=0",
    "method=robust",
]


def run_in_process(args: list[str], out: Path) -> dict:
    """The job of ``python -m mcexp ARGS`` run in this process into ``out``: its
    ``metrics.json`` less the volatile keys."""
    run_job(compose_cfg(args), out)
    return job_metrics_one(out)


def stop_after(k: int):
    """``train`` whose ``on_update`` (the job's checkpoint) is followed, after update ``k``,
    by :class:`~mcexp.experiment.train.Interrupted`: a job killed right after that update's
    checkpoint."""

    def train_until(objective, state, *, on_update, **kwargs):
        def save_then_stop(st):
            on_update(st)
            if st.updates_done == k:
                raise Interrupted(k)

        return train(objective, state, on_update=save_then_stop, **kwargs)

    return train_until


@pytest.mark.slow
@pytest.mark.parametrize("reuse", [0, 2])
def test_an_interrupted_job_resumes_to_the_same_numbers(tmp_path, reuse, monkeypatch, caplog):
    """A job stopped after update 3 of 8 (in-process, through the training's ``on_update``)
    resumes to the numbers of an uninterrupted one; also with PI-BB reusing samples, whose
    kept samples and costs the checkpoint holds."""
    args = ["+task=pih", "+experiment=smoke", "budget.updates=8", "budget.tol=0"]
    args += ["method=robust", f"optimizer.reuse={reuse}"]
    ref = run_in_process(args, tmp_path / "ref")
    run = tmp_path / "run"
    with monkeypatch.context() as patch:
        patch.setattr(job_module, "train", stop_after(3))
        with pytest.raises(Interrupted):
            run_in_process(args, run)
    assert len(checkpoint.load_json(run / "checkpoint.json")["extra"]["curve"]) == 3
    assert not (run / "metrics.json").exists()
    caplog.set_level(logging.INFO, logger="mcexp")
    resumed = run_in_process(args, run)
    assert "resuming after update 3" in caplog.text
    assert resumed == ref and ref["updates"] == 8


@pytest.mark.slow
def test_a_killed_job_resumes_to_the_same_numbers(tmp_path, caplog):
    """A real SIGKILL of ``python -m mcexp`` mid-training (PI-BB reusing samples): the job
    resumes (in this process) to the numbers of an uninterrupted run."""
    args = [*LONG, "optimizer.reuse=2"]
    ref = run_in_process(args, tmp_path / "ref")
    run = tmp_path / "run"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "mcexp", *args, f"hydra.run.dir={run}"],
        cwd=tmp_path,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 120
    done = 0
    while time.monotonic() < deadline and proc.poll() is None:
        try:
            done = len(checkpoint.load_json(run / "checkpoint.json")["extra"]["curve"])
        except checkpoint.CheckpointError:
            done = 0
        if done >= 5:
            break
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert 5 <= done < 25, f"could not catch the job mid-way (at update {done})"
    assert not (run / "metrics.json").exists()
    caplog.set_level(logging.INFO, logger="mcexp")
    assert run_in_process(args, run) == ref
    resumed = re.search(r"resuming after update (\d+)", caplog.text)
    assert resumed and done <= int(resumed.group(1)) < 25, caplog.text[-2000:]


def job_metrics_one(job: Path) -> dict:
    data = json.loads((job / "metrics.json").read_text())
    return {k: v for k, v in data.items() if k not in VOLATILE}


@pytest.mark.slow
def test_corrupt_checkpoint_and_results_restart_cleanly(tmp_path, caplog):
    job = tmp_path / "job"
    args = ["+task=pih", "+experiment=smoke"]
    good = run_in_process(args, job)
    (job / "metrics.json").write_text('{"task": "pi')  # a partial result
    (job / "checkpoint.npz").write_bytes(b"garbage")  # and a corrupt checkpoint
    caplog.set_level(logging.INFO, logger="mcexp")
    again = run_in_process(args, job)
    assert "unusable checkpoint" in caplog.text
    assert again == good


@pytest.mark.slow
def test_replay_reproduces_the_trials_and_renders(basic_sweep):
    job = next(basic_sweep.glob("*method=robust*"))
    assert "2/2 trials end as recorded" in mcexp_command(["replay", str(job), "--trial", "1"])
    assert (job / "replay_trial1.mp4").stat().st_size > 1000


BAD = [
    (["+task=pig"], "unknown task 'pig'; accepted: mmpih, pih, thin"),
    ([], "no task chosen"),
    (["+task=pih", "task.mu=-0.1"], "task.mu=-0.1: must be >= 0"),
    (["+task=pih", "task.mu_hole=-1"], "task.mu_hole=-1.0: must be >= 0"),
    (["+task=pih", "task.chamfer_ratio=0"], "task.chamfer_ratio=0.0: must be > 0"),
    (["+task=pih", "task.chamfer_ratio=0.9"], "walls, which would vanish"),
    (["+task=pih", "uncertainty.sigma_xy=-0.001"], "uncertainty.sigma_xy=-0.001: must be >= 0"),
    (["+task=pih", "uncertainty.sigma_theta_deg=-2"], "uncertainty.sigma_theta_deg=-2.0"),
    (["+task=pih", "uncertainty.sigma_theta_deg=1e6"], "must be between 0 and 45 (degrees)"),
    (["+task=pih", "uncertainty.frame=camera"], "uncertainty.frame='camera': must be one of"),
    (["+task=pih", "uncertainty.pivot_depth=-0.1"], "uncertainty.pivot_depth=-0.1: must be >= 0"),
    (["+task=pih", "seed=-1"], "seed=-1: must be an integer >= 0"),
    (["+task=pih", "optimizer.popsize=1"], "optimizer.popsize=1: must be an integer >= 2"),
    (
        ["+task=pih", "method=base", "optimizer.reuse=14"],
        "optimizer.reuse=14: must be an integer in [0, 13]",
    ),
    (["+task=pih", "optimizer=cmaes", "optimizer.reuse=2"], "optimizer.reuse: Key"),
    (["+task=pih", "method.scenarios=0"], "method.scenarios=0: must be an integer >= 1"),
    (["+task=pih", "eval.trials=0"], "eval.trials=0: must be an integer >= 1"),
    (["+task=pih", "policy.dt=0"], "policy.dt=0.0: must be > 0"),
    (["+task=pih", "policy.duration=-1"], "policy.duration=-1.0: must be > 0"),
    (["+task=pih", "policy.n_basis=0"], "policy.n_basis=0: must be an integer >= 1"),
    (["+task=pih", "task.clearance=-0.002"], "wider than its hole"),
    (["+task=pih", "task.peg_width=0.1", "task.clearance=-0.01"], "wider than its hole"),
    (["+task=pih", "task.mu=abc"], "task.mu: Value 'abc' of type 'str' could not be converted"),
    (["+task=pih", "optimizer.popsize=many"], "optimizer.popsize: Value 'many'"),
    (["+task=pih", "optimizer=nes"], "unknown optimizer 'nes'; accepted: cmaes, pibb"),
    (["+task=pih", "optimizer._target_=os.system"], "optimizer._target_='os.system': must be"),
    (["+task=pih", "budget.updates=0"], "budget.updates=0: must be an integer >= 1"),
    (["+task=pih", "optimizer=cmaes", "optimizer.elitist=true"], "optimizer.elitist: Key"),
    (
        ["+task=pih", "method=clever"],
        "unknown method 'clever'; accepted: base, ppo, robust, robust_dr, spiral, straight",
    ),
    (["+task=pih", "world=mars"], "unknown world 'mars'; accepted: proxy, sim"),
    (["+task=pih", "world=proxy", "world.kc=1.5"], "world.kc=1.5: must be in [0, 1)"),
    (["+task=pih", "world=proxy", "world.latency=-1"], "world.latency=-1.0: must be >= 0"),
    (["+task=pih", "world=proxy", "world.latency=3"], "world.latency=3.0: must be at most 1 s"),
    (["+task=pih", "world.mass=0.1"], "world.mass=0.1: must be 0 in world=sim"),
    (["+task=pih", "world=proxy", "world.gravity=1"], "world.gravity: Key 'gravity' not in"),
    (["+task=pih", "method=robust_dr"], "method.name='robust_dr': must be used with world=proxy"),
    (["+task=pih", "task.bogus=1"], "task.bogus: Key 'bogus' not in 'TaskConfig'"),
    (["+task=pih", "task.chamfer_ratio=0.1,0.2"], "need -m"),
    (["+task=pih", "cost.alpha=[1,1]"], "cost: alpha must be five non-negative weights"),
    (["+task=pih", "policy.dt=0.004"], "a whole multiple of physics.timestep"),
    (
        ["+task=pih", "policy.duration=1.005", "policy.dt=0.01"],
        "policy.duration=1.005: must be a whole multiple of dt (0.01)",
    ),
    (["+task=pih", "-m", "method.scenarios=0"], "method.scenarios=0"),
    # every float refuses nan and inf, naming the key
    (["+task=pih", "task.mu_hole=inf"], "task.mu_hole=inf: must be a finite number"),
    (["+task=pih", "task.mu=nan"], "task.mu=nan: must be a finite number"),
    (["+task=pih", "physics.kc=-inf"], "physics.kc=-inf: must be a finite number"),
    (["+task=pih", "optimizer.sigma=inf"], "optimizer.sigma=inf: must be a finite number"),
    (["+task=pih", "eval.mu=inf"], "eval.mu=inf: must be a finite number"),
    (["+task=pih", "cost.alpha=[1,1,1,inf,0]"], "cost.alpha=[1.0, 1.0, 1.0, inf, 0.0]: must be"),
    (["+task=pih", "world=proxy", "world.kc=nan"], "world.kc=nan: must be a finite number"),
    # the classes' own checks, named by the config's keys
    (["+task=pih", "optimizer.adaptation_rate=0"], "optimizer.adaptation_rate=0.0: must be in"),
    (["+task=pih", "optimizer.sigma_floor=-1"], "optimizer.sigma_floor=-1.0: must be >= 0"),
    (["+task=pih", "optimizer.eliteness=0"], "optimizer.eliteness=0.0: must be > 0"),
    (["+task=pih", "optimizer.covariance_decay=2"], "optimizer.covariance_decay=2.0: must be in"),
    (["+task=pih", "optimizer.sigma=0"], "optimizer.sigma=0.0: must be > 0"),
    (["+task=pih", "optimizer=cmaes", "optimizer.popsize=1"], "optimizer.popsize=1: must be"),
    (["+task=pih", "policy.width=0"], "policy.width=0.0: must be > 0"),
    (["+task=pih", "policy.alpha=-1"], "policy.alpha=-1.0: must be > 0"),
    (["+task=pih", "eval.mu=-1"], "eval.mu=-1.0: must be >= 0 (null: the training task.mu)"),
    (["+task=pih", "cost.k_r=0"], "cost: k0 must be three positive stiffnesses"),
    (["+task=pih", "cost.terminal_length=0"], "cost.terminal_length=0.0: must be > 0"),
    # more than any machine holds, refused before anything is built
    (
        ["+task=pih", "optimizer.popsize=100000000"],
        "optimizer.popsize=100000000, method.scenarios=20, policy.dur",
    ),
    (
        ["+task=pih", "eval.trials=1000000000"],
        "eval.trials=1000000000, policy.duration=2.0: the job needs",
    ),
]


@pytest.mark.parametrize(("args", "message"), BAD)
def test_bad_input_is_named_in_one_line(args, message):
    with pytest.raises(ConfigError) as err:
        precheck(args)
    assert message in str(err.value)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize(
    ("args", "new_process"),
    [
        pytest.param(["+task=pih", "task.mu=-0.1"], True, marks=pytest.mark.slow),
        (["+task=pig", "-m"], False),
        (["+task=pih", "task.mu=abc"], False),
    ],
)
def test_bad_input_exits_2_before_any_simulation(args, new_process, tmp_path, monkeypatch, capsys):
    """``python -m mcexp`` in a new process, or its ``main`` in this one."""
    if new_process:
        proc = mcexp(args, tmp_path, check=False)
        status, err = proc.returncode, proc.stderr
    else:
        monkeypatch.chdir(tmp_path)
        with pytest.raises(SystemExit) as exit_:
            app_main(args)
        status, err = exit_.value.code, capsys.readouterr().err
    assert status == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mcexp: error: ")
    assert "Traceback" not in err and not (tmp_path / "outputs").exists()


def test_the_task_sweep_is_declared_in_the_task_config():
    # 3 chamfers x 2 methods x 3 training seeds; 2 x 2 x 3
    assert precheck(["+task=pih", "+experiment=smoke", "-m"]) == 18
    assert precheck(["+task=mmpih", "+experiment=smoke", "-m"]) == 12
    assert precheck(["+task=pih", "+experiment=smoke", "-m", "seed=0"]) == 6
    assert precheck(["+task=pih", "+experiment=smoke"]) == 1


@pytest.mark.slow
def test_diverging_rollouts_are_penalised_counted_and_do_not_stop_training(tmp_path):
    job = tmp_path / "job"
    # exploration of 100 m: the pads are flung around and many rollouts diverge
    args = ["+task=pih", "+experiment=smoke", "optimizer.sigma=100", "eval.video=true"]
    metrics = run_in_process(args, job)
    assert metrics["updates"] == 2 and metrics["diverged_rollouts"] > 0
    assert np.isfinite(metrics["final_cost"]["total"])
    assert (job / "trial0.mp4").stat().st_size > 1000


@pytest.mark.slow
def test_checking_a_config_needs_no_mujoco():
    """The config layer reads SceneParams as plain data: validating a config imports no
    simulator (MuJoCo and dm_control made unimportable in a fresh interpreter)."""
    block = (
        "import sys; sys.modules['mujoco'] = None; sys.modules['dm_control'] = None; "
        "from mcexp.experiment.app import precheck; print(precheck(['+task=mmpih', '-m']))"
    )
    proc = subprocess.run(
        [sys.executable, "-c", block], capture_output=True, text=True, timeout=120, check=False
    )
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.strip() == "12"  # 2 chamfers x 2 methods x 3 seeds


def test_no_module_of_mcexp_imports_itself_back():
    """No import cycle, counting imports inside functions too (grimp, import-linter's
    graph): for every import a → b, b does not reach a."""
    import grimp

    graph = grimp.build_graph("mcexp")
    cycles = [
        (a, b)
        for a in sorted(graph.modules)
        for b in graph.find_modules_directly_imported_by(a)
        if graph.find_shortest_chain(importer=b, imported=a)
    ]
    assert not cycles, cycles[:5]


def test_a_job_is_named_by_the_overrides_that_vary_in_its_sweep():
    from mcexp.experiment.sweeplog import job_name

    overrides = ["+task=pih", "task.chamfer_ratio=0.128", "method=robust", "seed=1"]
    assert job_name(overrides, ["method", "seed"]) == "method=robust,seed=1"
    assert job_name(overrides, ["task.chamfer_ratio"]) == "task.chamfer_ratio=0.128"
    assert job_name(overrides, []) == ",".join(overrides)  # nothing varies: all of them
    assert job_name([], None) == "default"


def test_plan_names_the_keys_that_vary():
    from mcexp.experiment.app import plan

    jobs, keys = plan(["+task=pih", "-m", "seed=0", "method=base,robust"])
    assert jobs == 2 * 3 and set(keys) == {"method", "task.chamfer_ratio"}


def test_the_summary_table_reads_each_jobs_metrics(tmp_path):
    from mcexp.experiment.sweeplog import summary_table

    (tmp_path / "a").mkdir()
    metrics = {"task": "pih", "method": "base", "chamfer_ratio": 0.128, "seed": 0}
    metrics |= {"success": 7, "trials": 20, "best_cost": 12.5, "updates": 60, "wall_s": 30.0}
    (tmp_path / "a" / "metrics.json").write_text(json.dumps(metrics))
    table = summary_table(
        [
            {"job": "seed=0", "folder": str(tmp_path / "a"), "status": "done"},
            {"job": "seed=1", "folder": str(tmp_path / "b"), "status": "failed"},
        ]
    ).set_index("job")
    assert table.loc["seed=0", "success"] == "7/20" and table.loc["seed=0", "updates"] == 60
    assert table.loc["seed=1", "status"] == "failed" and pd.isna(table.loc["seed=1", "success"])
