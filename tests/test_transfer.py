"""Finished policies in the proxy world: mcexp.studies.transfer and a job's own proxy trials."""

import json

import imageio.v3 as iio
import numpy as np
import pandas as pd
import pytest
from conftest import TINY
from hydra import compose, initialize_config_dir

from mcexp.core.world import apply_bias
from mcexp.experiment.app import CONF_DIR
from mcexp.experiment.config import ConfigError
from mcexp.experiment.job import proxy_trials, run_job
from mcexp.sim.scene import TASKS
from mcexp.studies.transfer import in_both_worlds, main, proxy_ranges, transfer

# three trials, so that a paired table has more than two rows
SMALL = [o for o in TINY if not o.startswith("eval.trials=")] + ["eval.trials=3"]


def _cfg(overrides):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=["+task=pih", *SMALL, *overrides])


@pytest.fixture(scope="module")
def jobs(tmp_path_factory):
    """A tiny sweep: base and robust in sim, robust_dr trained and tested in the proxy."""
    root = tmp_path_factory.mktemp("sweep") / "pih"
    for name, extra in (
        ("base", ["method=base"]),
        ("robust", ["method=robust"]),
        ("robust_dr", ["method=robust_dr", "world=proxy"]),
    ):
        run_job(_cfg(extra), root / name)
    return root


def test_a_proxy_job_writes_both_worlds_on_the_same_holes(jobs):
    dr = jobs / "robust_dr"
    metrics = json.loads((dr / "metrics.json").read_text())
    sim, proxy = pd.read_csv(dr / "trials.csv"), pd.read_csv(dr / "trials_proxy.csv")
    assert metrics["world"] == "proxy" and metrics["success_proxy"] == proxy["success"].sum()
    assert len(sim) == len(proxy) == 3
    # the proxy's holes are the sim trials moved by the run's one bias, about the target frame
    cfg = _cfg(["method=robust_dr", "world=proxy"])
    _, _, bias = proxy_trials(cfg, TASKS["pih"], 0.002)
    assert np.abs(bias[:2]).max() > 0 and bias[2] != 0
    offsets = sim[["dx_mm", "dy_mm", "dtheta_deg"]].to_numpy() * [1e-3, 1e-3, np.pi / 180]
    lever = TASKS["pih"].tip_drop - TASKS["pih"].insertion_depth
    moved = apply_bias(offsets, bias, lever)
    recorded = proxy[["dx_mm", "dy_mm", "dtheta_deg"]].to_numpy() * [1e-3, 1e-3, np.pi / 180]
    np.testing.assert_allclose(recorded, moved, atol=1e-12)
    assert {"kc1_factor", "latency_steps", "grasp_offset_mm"} <= set(proxy.columns)
    robust = json.loads((jobs / "robust" / "metrics.json").read_text())
    assert robust["world"] == "sim" and robust["success_proxy"] is None
    assert not (jobs / "robust" / "trials_proxy.csv").exists()


def test_transfer_tests_every_policy_and_reproduces_a_jobs_own_proxy_trials(jobs, tmp_path):
    summary = transfer([jobs], tmp_path / "out", world=proxy_ranges(), with_gaps=True)
    trials = pd.read_csv(tmp_path / "out" / "trials_proxy.csv")
    assert summary["jobs"] == 3 and len(trials) == 9
    assert summary["own_proxy_trials_compared"] == 1
    assert summary["own_proxy_trials_reproduced"] == 1
    # one training seed: every method faced the same proxy holes and physics
    per = trials.pivot_table(index="trial", columns="method", values="kc1_factor")
    np.testing.assert_array_equal(per["base"], per["robust"])
    np.testing.assert_array_equal(per["base"], per["robust_dr"])
    gaps = pd.read_csv(tmp_path / "out" / "gaps.csv")
    # every non-zero range: two ends, latency and noise one
    assert len(gaps) == 3 * (2 * 10 - 2)
    assert set(gaps["level"]) == {"low", "high"} and (gaps["trials"] == 3).all()


def test_a_proxy_with_every_range_zero_reproduces_the_sim_trials(jobs, tmp_path):
    zero = {k: 0.0 for k in proxy_ranges() if k != "name"}
    transfer([jobs], tmp_path / "zero", world={**proxy_ranges(), **zero})
    trials = pd.read_csv(tmp_path / "zero" / "trials_proxy.csv")
    for method in ("base", "robust"):
        sim = pd.read_csv(jobs / method / "trials.csv")
        mine = trials[trials["method"] == method].reset_index(drop=True)
        np.testing.assert_array_equal(mine["success"], sim["success"])
        np.testing.assert_array_equal(mine["cost"], sim["cost"])


def test_the_side_by_side_video_renders_from_saved_frames(jobs, tmp_path):
    """From the job's and the transfer's frames (no simulation: MuJoCo's rollout is not
    called), with the recorded outcomes; the same video as simulating both worlds again."""
    from unittest import mock

    from mcexp.studies.transfer import side_by_side

    transfer([jobs], tmp_path / "t", world=proxy_ranges())
    frames = np.load(tmp_path / "t" / "frames" / f"{jobs.name}__robust_dr.npz")
    assert frames["state"].shape[:2] == (3, len(frames["steps"]))
    with mock.patch("mcexp.studies.transfer.in_both_worlds", side_effect=AssertionError):
        video, reasons = side_by_side(
            jobs / "robust_dr", tmp_path / "a.mp4", 1, transferred=tmp_path / "t"
        )
    own = pd.read_csv(jobs / "robust_dr" / "trials_proxy.csv")
    assert reasons == (
        pd.read_csv(jobs / "robust_dr" / "trials.csv").loc[1, "reason"],
        own.loc[1, "reason"],
    )
    again, simulated = side_by_side(jobs / "robust_dr", tmp_path / "b.mp4", 1)
    assert simulated == reasons and video.stat().st_size > 1000
    a = iio.imread(video, plugin="FFMPEG")
    b = iio.imread(again, plugin="FFMPEG")
    assert a.shape == b.shape and np.abs(a.astype(int) - b.astype(int)).mean() < 2.0


def test_both_worlds_replay_the_recorded_trials(jobs):
    _, _, (plain, proxy) = in_both_worlds(jobs / "robust_dr", 1)
    sim = pd.read_csv(jobs / "robust_dr" / "trials.csv")
    own = pd.read_csv(jobs / "robust_dr" / "trials_proxy.csv")
    assert plain.reason[0] == sim.loc[1, "reason"] and proxy.reason[0] == own.loc[1, "reason"]


def test_bad_ranges_and_folders_are_refused_in_one_line(jobs, capsys, tmp_path):
    with pytest.raises(ConfigError, match=r"^world\.gravity: unknown range; accepted: pad_mu"):
        proxy_ranges({"gravity": 1.0})
    with pytest.raises(ConfigError, match=r"^world\.kc=1\.5: must be in \[0, 1\)"):
        proxy_ranges({"kc": 1.5})
    for argv, text in (
        ([str(jobs), "--set", "kc=x"], "world.kc='x': must be a number"),
        ([str(jobs), "--set", "kc"], "must be KEY=VALUE"),
        ([str(tmp_path / "nowhere")], "no such folder"),
        ([str(tmp_path)], "no finished job folder"),
    ):
        with pytest.raises(SystemExit) as exit_:
            main(argv)
        err = capsys.readouterr().err
        assert exit_.value.code == 2 and text in err and len(err.strip().splitlines()) == 1
