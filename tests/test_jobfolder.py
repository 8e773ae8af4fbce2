"""The job folder's format, written by run_job and read back through its one owner."""

import os
import re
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
    metrics = read_metrics(job)
    sim, proxy = read_trials(job), read_trials(job, "proxy")
    assert metrics["success"] == int(sim["success"].sum()) and metrics["trials"] == len(sim)
    assert metrics["success_proxy"] == int(proxy["success"].sum()) and len(proxy) == len(sim)
    dmp, theta, u0, goal = load_policy(job)
    assert isinstance(dmp, DMP) and theta.shape == dmp.shape == (4, 2)
    scene = TASKS["pih"]
    np.testing.assert_allclose(
        u0.reshape(2, 2)[:, 0], [-scene.r + scene.squeeze, scene.r - scene.squeeze]
    )
    drop = scene.tip_drop - scene.insertion_depth  # the goal: the grasp at full insertion
    np.testing.assert_allclose(goal.reshape(2, 2)[:, 1], [drop, drop])
    np.testing.assert_array_equal(load_policy(job / "policy.npz")[1], theta)
    # the saved nominal rollout is the policy re-simulated at the estimate (a slow twin)
    from mcexp.experiment.jobfolder import read_nominal
    from mcexp.experiment.replay import nominal, simulate_job

    saved = read_nominal(job)
    assert read_nominal(job.parent) is None  # not a job folder: nothing saved
    for key, value in nominal(job).items():
        np.testing.assert_array_equal(value, saved[key])
    _, traj, _ = simulate_job(job, np.zeros(3))
    np.testing.assert_array_equal(saved["z"], traj.z[0])
    np.testing.assert_array_equal(saved["normal_force"], traj.normal_force[0])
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
