"""The job folder's format, written by run_job and read back through its one owner."""

import os
import re
import shutil
import stat
from pathlib import Path

import numpy as np
import pytest
from conftest import TINY
from hydra import compose, initialize_config_dir

from mcexp.core.dmp import DMP
from mcexp.experiment import checkpoint
from mcexp.experiment.app import CONF_DIR
from mcexp.experiment.job import run_job
from mcexp.experiment.jobfolder import (
    RESULT_FILES,
    find_jobs,
    hole_offsets,
    load_policy,
    read_metrics,
    read_trials,
    write_csv,
)
from mcexp.experiment.replay import replay
from mcexp.experiment.result import ResultError
from mcexp.sim.scene import TASKS

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def job(tmp_path_factory):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["+task=pih", *TINY, "world=proxy"])
    out = tmp_path_factory.mktemp("sweep") / "a" / "job"
    run_job(cfg, out)
    return out


def test_the_readme_names_every_file_of_the_folder():
    text = (ROOT / "README.md").read_text()
    section = text[text.index("**Job folder**") :].split("\n\n")[0]
    for name in (*RESULT_FILES, "trials_proxy.csv", "nominal.npz", "frames.npz"):
        assert f"`{name}`" in section, name


def test_a_finished_job_round_trips(job):
    assert all((job / name).exists() for name in RESULT_FILES)
    assert find_jobs([job.parent.parent]) == [job] == find_jobs([job])
    metrics = read_metrics(job).evaluation
    sim, proxy = read_trials(job), read_trials(job, "proxy")
    assert metrics.success == int(sim["success"].sum()) and metrics.trials == len(sim)
    assert metrics.success_proxy == int(proxy["success"].sum()) and len(proxy) == len(sim)
    dmp, theta, u0, goal = load_policy(job)
    assert isinstance(dmp, DMP) and theta.shape == dmp.shape == (4, 2)
    scene = TASKS["pih"]
    np.testing.assert_allclose(
        u0.reshape(2, 2)[:, 0], [-scene.r + scene.squeeze, scene.r - scene.squeeze]
    )
    drop = scene.tip_drop - scene.insertion_depth  # the goal: the grasp at full insertion
    np.testing.assert_allclose(goal.reshape(2, 2)[:, 1], [drop, drop])
    np.testing.assert_array_equal(np.load(job / "policy.npz")["theta"], theta)
    # the saved nominal rollout is the policy re-simulated at the estimate (a slow twin)
    from mcexp.experiment.jobfolder import read_nominal
    from mcexp.experiment.replay import simulate_job

    saved = read_nominal(job)
    with pytest.raises(ResultError, match=r"no nominal\.npz .*mcexp upgrade"):
        read_nominal(job.parent)  # not a job folder: nothing saved
    _, traj, _ = simulate_job(job, np.zeros(3))
    assert set(saved) == {"time", "z", "controls", "pivots", "normal_force", "tangential_force"}
    np.testing.assert_array_equal(saved["time"], traj.time)
    for key in ("z", "controls", "pivots", "normal_force", "tangential_force"):
        np.testing.assert_array_equal(saved[key], getattr(traj, key)[0])
    # the saved frames are the test trials' states (float32), every 1/25 s and the last step
    from mcexp.experiment.jobfolder import read_frames

    frames = read_frames(job)
    offsets = sim[["dx_mm", "dy_mm", "dtheta_deg"]].to_numpy() * [1e-3, 1e-3, np.pi / 180]
    np.testing.assert_allclose(hole_offsets(sim), offsets, rtol=1e-15, atol=1e-18)
    _, again, _ = simulate_job(job, offsets)
    steps = frames["steps"]
    assert steps[0] == 0 and steps[-1] == again.state.shape[1] - 1 and np.all(np.diff(steps) > 0)
    np.testing.assert_allclose(frames["state"], again.state[:, steps], rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(frames["fixture"], again.fixture, atol=1e-12)
    # the controls alone replay every trial to its recorded end
    result = replay(job, 0, video=False)
    assert result["agree"] == result["trials"] == len(sim)


@pytest.mark.parametrize(("umask", "mode"), [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_files_follow_the_umask(tmp_path, umask, mode):
    old = os.umask(umask)
    try:
        checkpoint.save_json(tmp_path / "a.json", {"x": 1})
        write_csv(tmp_path / "b.csv", [{"x": 1}])
    finally:
        os.umask(old)
    for name in ("a.json", "b.csv"):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == mode


def test_write_csv_is_atomic_and_leaves_no_temporary(tmp_path):
    write_csv(tmp_path / "t.csv", [{"a": 1, "b": 2.5}], float_format="%.3g")
    assert (tmp_path / "t.csv").read_text() == "a,b\n1,2.5\n"
    assert not [p for p in tmp_path.iterdir() if re.match(r"\.t\.csv\..*\.tmp", p.name)]


# ---------------------------------------------------------------------------- JobResult

METRIC_KEYS = {
    *("study", "task", "method", "optimizer", "world", "frame", "seed", "eval_seed"),
    *("chamfer_ratio", "mu", "mu_hole", "eval_mu", "scenarios", "exploration_mm", "elitist"),
    *("success", "trials", "reasons", "success_proxy", "success_straight"),
    *("median_entry_tilt_deg", "crossed_fraction", "max_rotation_deg", "mean_squeeze_N"),
    *("final_cost", "start_cost", "best_cost", "mean_final_cost", "improvement", "flat_curve"),
    *("updates", "converged", "rollouts_simulated", "diverged_rollouts"),
    *("threads", "wall_s", "config_digest", "finished_at", "versions", "git_commit"),
}
"""The keys of ``metrics.json`` as jobs wrote them before it was typed (40)."""


def test_reading_a_job_gives_what_its_files_hold(job):
    """JobResult.read against the raw files (json, yaml, pandas, numpy), not against itself."""
    import json

    import pandas as pd
    import yaml

    from mcexp.experiment.jobfolder import JobResult

    result = JobResult.read(job)
    raw = json.loads((job / "metrics.json").read_text())
    assert len(METRIC_KEYS) == 40 and set(raw) == METRIC_KEYS | {"schema_version"}
    assert result.metrics.to_json() == raw and raw["schema_version"] == 1
    # the file is the metrics as every JSON file of the project is written: sorted, indented
    assert (job / "metrics.json").read_text() == json.dumps(raw, indent=2, sort_keys=True) + "\n"
    m = result.metrics
    assert (m.identity.task, m.identity.method, m.identity.world) == ("pih", "robust", "proxy")
    assert m.evaluation.success == raw["success"] and m.training.final_cost == raw["final_cost"]
    assert m.run.config_digest == raw["config_digest"] and m.setting.mu == raw["mu"]
    assert result.config == yaml.safe_load((job / "config.yaml").read_text())
    pd.testing.assert_frame_equal(result.curve, pd.read_csv(job / "curve.csv"))
    pd.testing.assert_frame_equal(result.trials, pd.read_csv(job / "trials.csv"))
    pd.testing.assert_frame_equal(result.proxy_trials, pd.read_csv(job / "trials_proxy.csv"))
    with np.load(job / "policy.npz") as policy:
        assert set(policy.files) == set(result.policy.to_arrays())
        for key in policy.files:
            np.testing.assert_array_equal(policy[key], getattr(result.policy, key))
    for name, arrays in (("nominal.npz", result.nominal), ("frames.npz", result.frames)):
        with np.load(job / name) as saved:
            assert set(saved.files) == set(arrays)
            for key in saved.files:
                np.testing.assert_array_equal(saved[key], arrays[key])


def test_a_config_reads_as_omegaconf_reads_it(job, tmp_path):
    """The fast loader against OmegaConf's own: a real job's config.yaml, and YAML that tells
    the loaders apart (floats with and without a point, ints, nulls, booleans, strings that
    look like numbers, lists); a key written twice is refused in one line, as OmegaConf
    refuses it."""
    from omegaconf import OmegaConf

    from mcexp.experiment.jobfolder import read_config

    ours = OmegaConf.to_container(read_config(job), resolve=False)
    assert ours == OmegaConf.to_container(OmegaConf.load(job / "config.yaml"), resolve=False)
    text = (
        "a: 1e-3\nb: -2.5E+4\nc: .5\nd: 7\ne: null\nf: true\ng: '1e-3'\n"
        "h: [1, 2.0, x]\ni: {j: 1_000, k: 0x10, l: .inf}\nm: 1.0e-05\nn: 3e4\n"
    )
    folder = tmp_path / "job"
    shutil.copytree(job, folder)
    (folder / "config.yaml").write_text(text)
    theirs = OmegaConf.to_container(OmegaConf.create(text), resolve=False)
    got = OmegaConf.to_container(read_config(folder), resolve=False)
    assert {k: got[k] for k in theirs} == theirs  # (and the upgrade's world.name)
    (folder / "config.yaml").write_text("a: 1\nb: 2\na: 3\n")
    with pytest.raises(
        checkpoint.CheckpointError, match=r"config.yaml: .*\(duplicate key 'a' at line 3\)$"
    ):
        read_config(folder)


def test_a_job_result_round_trips_to_the_same_bytes(job, tmp_path):
    import pandas as pd

    from mcexp.experiment.jobfolder import JobResult

    first = JobResult.read(job)
    first.write(tmp_path / "copy")
    for name in ("config.yaml", "curve.csv", "trials.csv", "trials_proxy.csv", "metrics.json"):
        assert (tmp_path / "copy" / name).read_bytes() == (job / name).read_bytes(), name
    again = JobResult.read(tmp_path / "copy")
    assert again.metrics == first.metrics and again.config == first.config
    for a, b in ((first.curve, again.curve), (first.trials, again.trials)):
        pd.testing.assert_frame_equal(a, b)
    for name in ("policy.npz", "nominal.npz", "frames.npz"):
        with np.load(job / name) as a, np.load(tmp_path / "copy" / name) as b:
            assert a.files == b.files
            for key in a.files:
                assert a[key].dtype == b[key].dtype
                np.testing.assert_array_equal(a[key], b[key])


def test_metrics_refuse_a_missing_or_mistyped_key_and_a_newer_schema(job):
    import json

    from mcexp.experiment.result import Metrics

    doc = json.loads((job / "metrics.json").read_text())
    for key, value, message in (
        ("success", None, r"no key 'success'"),
        ("trials", "two", r"trials='two': must be int"),
        ("flat_curve", 1, r"flat_curve=1: must be bool"),
        ("schema_version", 2, r"schema_version=2: must be 1"),
    ):
        bad = dict(doc)
        if value is None:
            del bad[key]
        else:
            bad[key] = value
        with pytest.raises(ResultError, match=message):
            Metrics.from_json(bad)


# ---------------------------------------------------------------------------- older folders


def _age(job: Path, old: Path) -> dict:
    """A copy of ``job`` as an older version wrote it: metrics without ``schema_version``
    and the keys added later, a curve without ``best_total`` and ``simulated``, a config
    without ``eval.mu``, ``world`` and ``uncertainty.frame``, and no nominal rollout or
    frames (and ``rl.hold``).  Returns the metrics it keeps."""
    import json
    import shutil

    import pandas as pd
    import yaml

    shutil.copytree(job, old)
    metrics = json.loads((old / "metrics.json").read_text())
    for key in ("schema_version", "study", "frame", "eval_mu", "world", "success_proxy"):
        del metrics[key]
    for key in ("flat_curve", "improvement", "elitist", "start_cost", "mean_final_cost"):
        del metrics[key]
    (old / "metrics.json").write_text(json.dumps(metrics))
    curve = pd.read_csv(old / "curve.csv").drop(columns=["best_total", "simulated"])
    curve.to_csv(old / "curve.csv", index=False)
    cfg = yaml.safe_load((old / "config.yaml").read_text())
    del cfg["eval"]["mu"], cfg["world"], cfg["uncertainty"]["frame"], cfg["rl"]["hold"]
    (old / "config.yaml").write_text(yaml.safe_dump(cfg))
    for name in ("nominal.npz", "frames.npz", "trials_proxy.csv"):
        (old / name).unlink()
    return metrics


def test_an_older_folder_reads_as_the_current_format(job, tmp_path):
    import pandas as pd

    from mcexp.experiment.jobfolder import (
        JobResult,
        read_config,
        read_curve,
        read_frames,
        read_nominal,
    )

    kept = _age(job, tmp_path / "old")
    old = tmp_path / "old"
    m = read_metrics(old)
    assert m.schema_version == 1
    assert (m.identity.study, m.identity.frame, m.identity.world) == ("table1", "entrance", "sim")
    assert m.setting.eval_mu == kept["mu"]  # the training friction: no eval.mu then
    assert m.evaluation.success_proxy is None and m.setting.elitist is None
    assert m.evaluation.success == kept["success"] and m.run.wall_s == kept["wall_s"]
    # flatness from the curve: the incumbent is the best mean policy so far
    raw = pd.read_csv(old / "curve.csv")
    start, best = raw["mean_total"].iloc[0], raw["mean_total"].min()
    assert m.training.improvement == pytest.approx((start - best) / start, rel=1e-12)
    assert m.training.flat_curve == ((start - best) / start < 0.05)
    curve = read_curve(old)
    np.testing.assert_array_equal(curve["best_total"], np.minimum.accumulate(raw["mean_total"]))
    # every update simulated its popsize + 1 policies on each of its 2 scenarios
    assert list(curve["simulated"]) == [(3 + 1) * 2] * len(raw)
    cfg = read_config(old)
    assert cfg.eval.mu is None and cfg.world.name == "sim"
    assert cfg.uncertainty.frame == "entrance"
    assert cfg.rl.hold == 1  # every action held for one policy.dt, as before the key existed
    result = JobResult.read(old)
    assert result.nominal is None and result.frames is None and result.proxy_trials is None
    for reader in (read_nominal, read_frames):
        with pytest.raises(ResultError, match=f"{old}: no .*: add it with `mcexp upgrade {old}`"):
            reader(old)


def test_mcexp_upgrade_adds_what_only_a_simulation_makes_once(job, tmp_path, capsys):
    import json

    from mcexp.experiment.jobfolder import read_frames, read_nominal
    from mcexp.experiment.upgrade import main, upgrade_folder

    _age(job, tmp_path / "sweep" / "old")
    old = tmp_path / "sweep" / "old"
    main([str(tmp_path / "sweep")])
    out = capsys.readouterr().out
    assert out == (
        f"{old}: nominal rollout re-simulated; test trials' frames re-simulated; schema 0 -> 1\n"
    )
    metrics = json.loads((old / "metrics.json").read_text())
    assert metrics["schema_version"] == 1 and set(metrics) == METRIC_KEYS | {"schema_version"}
    assert metrics["frame"] == "entrance" and metrics["elitist"] is None
    # the same rollouts the job saved (the job's own files are the independent record)
    saved, again = checkpoint.load_npz(job / "nominal.npz"), read_nominal(old)
    assert set(saved) == set(again)
    for key in saved:
        np.testing.assert_array_equal(saved[key], again[key])
    frames, remade = checkpoint.load_npz(job / "frames.npz"), read_frames(old)
    np.testing.assert_array_equal(frames["steps"], remade["steps"])
    np.testing.assert_allclose(frames["state"], remade["state"], rtol=1e-6, atol=1e-6)
    stamp = (old / "metrics.json").stat().st_mtime_ns
    assert upgrade_folder(old) == [] and (old / "metrics.json").stat().st_mtime_ns == stamp


def test_mcexp_upgrade_refuses_a_folder_without_jobs(tmp_path, capsys):
    from mcexp.experiment.upgrade import main

    for path, message in ((tmp_path, "no finished job folder under"), (tmp_path / "x", "no such")):
        with pytest.raises(SystemExit) as exit_:
            main([str(path)])
        assert exit_.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith(f"mcexp upgrade: error: {message}")


# ---------------------------------------------------------------------------- one owner

JOB_FILE_NAMES = {
    *("config.yaml", "policy.npz", "curve.csv", "trials.csv", "trials_proxy.csv"),
    *("nominal.npz", "frames.npz", "metrics.json", "checkpoint.json", "checkpoint.npz"),
}
OWNER = "mcexp/experiment/jobfolder.py"
PENDING: set[str] = set()
"""Modules still to move onto the job folder's readers (none)."""
NOT_JOB_FILES = {
    ("mcexp/studies/transfer.py", "trials_proxy.csv"): "the transfer study's own output table",
    ("mcexp/analysis/report/collect.py", "trials_proxy.csv"): "reads the transfer study's table",
}
"""A module's own output file that shares a job file's name."""


def _docstrings(tree) -> set[int]:
    import ast

    ids = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                ids.add(id(body[0].value))
    # a bare string statement after a constant documents it (attribute docstrings)
    for node in ast.walk(tree):
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant):
            ids.add(id(node.value))
    return ids


def job_file_uses(source: str, names=frozenset(JOB_FILE_NAMES)) -> list[str]:
    """Where ``source`` names a job file: a string literal that is the name or a path ending
    in it (docstrings aside), or one of the job folder module's file-name constants."""
    import ast

    from mcexp.experiment import jobfolder

    constants = {
        k for k, v in vars(jobfolder).items() if k.isupper() and v in (*names, "checkpoint")
    }
    constants |= {"RESULT_FILES", "JOB_FILES"}
    tree = ast.parse(source)
    docs = _docstrings(tree)
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, str) and id(node) not in docs:
            tail = node.value.rsplit("/", 1)[-1]
            if tail in names:
                found.append(f"line {node.lineno}: {node.value!r}")
        elif isinstance(node, ast.ImportFrom) and node.module == "mcexp.experiment.jobfolder":
            found += [
                f"line {node.lineno}: imports {a.name}" for a in node.names if a.name in constants
            ]
        elif isinstance(node, ast.Attribute) and node.attr in constants:
            if isinstance(node.value, ast.Name) and node.value.id == "jobfolder":
                found.append(f"line {node.lineno}: jobfolder.{node.attr}")
    return found


def test_the_scan_finds_a_job_file_opened_by_name():
    source = '''"""Reads ``metrics.json``."""
import json
from mcexp.experiment.jobfolder import METRICS, find_jobs
from mcexp.experiment import jobfolder

def f(job):
    """The ``curve.csv`` of a job."""
    print("the metrics.json of each job")
    return (json.loads((job / "metrics.json").read_text()),
        job / f"sub/{job}" / "a/curve.csv", jobfolder.NOMINAL)
'''
    found = job_file_uses(source)
    lines = sorted(int(f.split(":")[0].removeprefix("line ")) for f in found)
    assert lines == [3, 9, 10, 10], found  # the import, two literals, the attribute
    assert job_file_uses('X = "summary.csv"\n"""The ``metrics.json`` keys."""\n') == []


def test_no_module_but_the_job_folder_opens_a_job_file_by_name():
    offenders = {}
    for path in sorted((ROOT / "mcexp").rglob("*.py")):
        rel = path.relative_to(ROOT).as_posix()
        if rel == OWNER or rel in PENDING or any(rel.startswith(p) for p in PENDING):
            continue
        own = {name for (module, name) in NOT_JOB_FILES if module == rel}
        found = job_file_uses(path.read_text(), frozenset(JOB_FILE_NAMES - own))
        if found:
            offenders[rel] = found
    assert offenders == {}, "read and write job files through mcexp.experiment.jobfolder"
    # the owner does name them all, once each
    owner = (ROOT / OWNER).read_text()
    assert all(
        owner.count(f'"{name}"') == 1
        for name in JOB_FILE_NAMES - {"checkpoint.json", "checkpoint.npz"}
    )


def test_trials_are_read_in_the_sim_or_the_proxy_world_only(tmp_path):
    with pytest.raises(ValueError, match=r"world='real': must be 'sim' or 'proxy'"):
        read_trials(tmp_path, world="real")
