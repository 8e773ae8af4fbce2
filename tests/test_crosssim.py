"""The cross-simulator study (``mcexp drake``, :mod:`mcexp.studies.crosssim`): the capture
law's arithmetic, the grid, the agreement and conclusion tables on constructed replays, the
SAP fallback, and the command's refusals."""

from __future__ import annotations

import importlib.util
import math
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
from scipy.stats import binomtest, norm

from mcexp.core.paper import TABLE1
from mcexp.core.uncertainty import PoseUncertainty, entrance_lateral_std
from mcexp.studies import crosssim
from mcexp.studies.probe import ROWS

HAVE_DRAKE = importlib.util.find_spec("pydrake") is not None
needs_drake = pytest.mark.skipif(not HAVE_DRAKE, reason="needs the drake extra (pydrake)")


@pytest.mark.parametrize(("c", "sigma"), [(0.03, 0.032), (0.01, 0.032), (0.015, 0.005)])
def test_law_is_the_normal_mass_within_the_chamfer(c, sigma):
    assert crosssim.law(c, sigma) == pytest.approx(2 * norm.cdf(c / sigma) - 1, rel=1e-12)


def test_a_box_curve_under_the_normal_gives_the_law():
    """A capture curve that succeeds exactly within ±a: its rate under N(0, σ²) is the law's
    at a, to the grid's resolution (each cell's mass is at most step/(σ√(2π)))."""
    sigma, a = 0.032, 0.02
    dx = np.linspace(-0.1, 0.1, 2001)
    step = dx[1] - dx[0]
    rate = crosssim.curve_rate(dx, np.abs(dx) <= a, sigma)
    assert rate == pytest.approx(
        crosssim.law(a, sigma), abs=step / (sigma * math.sqrt(2 * math.pi))
    )
    # every point a success, the grid ±3σ: the normal's mass over the grid and half a step
    wide = np.linspace(-3 * sigma, 3 * sigma, 61)
    half = 3 * sigma + 0.5 * (wide[1] - wide[0])
    assert crosssim.curve_rate(wide, np.ones(61), sigma) == pytest.approx(
        2 * norm.cdf(half / sigma) - 1, rel=1e-12
    )


def test_capture_edges_are_the_run_around_zero():
    dx = np.array([-3.0, -2.0, -1.0, 0.0, 1.0, 2.0, 3.0])
    assert crosssim.capture_edges(dx, [1, 0, 1, 1, 1, 0, 1]) == (-1.0, 1.0)
    assert crosssim.capture_edges(dx[::-1], [1, 0, 1, 1, 1, 1, 0]) == (-2.0, 1.0)
    assert all(math.isnan(e) for e in crosssim.capture_edges(dx, [1, 1, 1, 0, 1, 1, 1]))


def test_the_capture_table_reads_each_simulators_edges_and_says_where_none_captured():
    """The chapter's capture table from a hand-made grid: on pih 0.256 MuJoCo captures over
    −10 … +10 mm and Drake at no grid point (it fails at δx = 0), on pih 0.128 both capture
    at the centre alone; one tilt, the columns' numbers those of the law and the curve."""
    from mcexp.studies.crossverdicts import capture_table

    dx = [-20.0, -10.0, 0.0, 10.0, 20.0]
    wins = {
        ("mujoco", 0.256): [0, 1, 1, 1, 0],
        ("drake", 0.256): [0, 1, 0, 1, 0],
        ("mujoco", 0.128): [0, 0, 1, 0, 0],
        ("drake", 0.128): [0, 0, 1, 0, 0],
    }
    grid = pd.DataFrame(
        [
            dict(simulator=sim, task="pih", chamfer_ratio=r, dx_mm=x, dtheta_deg=0.0, success=w)
            for (sim, r), ws in wins.items()
            for x, w in zip(dx, ws, strict=True)
        ]
    )
    law = crosssim.capture_law(grid)
    table = capture_table(law).set_index("row")
    assert list(table.index) == ["pih 0.256", "pih 0.128"]
    assert table.loc["pih 0.256", "MuJoCo edges (mm)"] == "-10.0 … +10.0"
    assert table.loc["pih 0.256", "Drake edges (mm)"] == "no capture"
    assert table.loc["pih 0.128", "Drake edges (mm)"] == "+0.0 … +0.0"
    for ratio in (0.256, 0.128):
        p = crosssim._row_params("pih", ratio)
        sigma = entrance_lateral_std(PoseUncertainty(), p)
        line = table.loc[f"pih {ratio:g}"]
        assert line["c (mm)"] == f"{p.chamfer * 1e3:.1f}"
        assert line["law P"] == f"{math.erf(p.chamfer / (sigma * math.sqrt(2))):.2f}"
        # the curve's P: each grid point's normal mass over its 10 mm cell
        for sim, name in (("mujoco", "MuJoCo"), ("drake", "Drake")):
            cells = [
                norm.cdf((x + 5) / (sigma * 1e3)) - norm.cdf((x - 5) / (sigma * 1e3)) for x in dx
            ]
            rate = sum(c * w for c, w in zip(cells, wins[(sim, ratio)], strict=True))
            assert line[f"{name} curve P"] == f"{rate:.2f}"


def test_capture_grid_spans_the_chamfer_and_the_tilts():
    from mcexp.sim.scene import build_scene

    p = build_scene("pih", chamfer_ratio=0.256).params
    poses = crosssim.capture_poses(p, 5, 3)
    assert poses.shape == (15, 3) and not poses[:, 1].any()
    half = crosssim.SPAN * (p.chamfer + 0.5 * p.clearance)
    np.testing.assert_allclose(sorted(set(poses[:, 0])), np.linspace(-half, half, 5))
    s_th = PoseUncertainty().sigma[2]
    np.testing.assert_allclose(sorted(set(poses[:, 2])), [-2 * s_th, 0.0, 2 * s_th])
    assert not crosssim.capture_poses(p, 3, 1)[:, 2].any()
    with pytest.raises(ValueError, match="n >= 2 offsets"):
        crosssim.capture_poses(p, 1, 1)


def test_straight_controls_are_what_mujoco_applies():
    """The set points Drake replays are those the MuJoCo objective applies for the straight
    insertion's DMP at Θ = 0 (:func:`mcexp.studies.probe.straight_trials`)."""
    from mcexp.experiment.objective import Objective
    from mcexp.sim.rollout import Simulator
    from mcexp.sim.scene import build_scene
    from mcexp.studies.probe import straight_dmp

    scene = build_scene("mmpih", chamfer_ratio=0.128)
    dmp = straight_dmp()
    with Simulator(scene, nthread=1) as sim:
        objective = Objective(sim, dmp, np.zeros((1, 3)), scene.insertion_goal().ravel())
        expected = objective.controls(np.zeros((1, *dmp.shape)))[0]
    np.testing.assert_array_equal(crosssim.straight_controls(scene.params), expected)


def _replay(groups: dict[tuple, tuple[list[bool], list[bool]]], **extra) -> pd.DataFrame:
    """A replay table: per group key (study, task, ratio, method, mu, eval_mu) the MuJoCo and
    Drake successes of its trials (one seed, trials 0…n−1)."""
    rows = []
    for (study, task, ratio, method, mu, eval_mu), (m, d) in groups.items():
        for k, (a, b) in enumerate(zip(m, d, strict=True)):
            row = dict(study=study, task=task, chamfer_ratio=ratio, method=method, mu=mu)
            row.update(eval_mu=eval_mu, seed=0, trial=k, success_mujoco=a, success_drake=b)
            for sim in ("mujoco", "drake"):
                row[f"reason_{sim}"] = "success" if (a if sim == "mujoco" else b) else "jammed"
                for col in ("entry_tilt_deg", "lateral_travel_mm", "max_rotation_deg"):
                    row[f"{col}_{sim}"] = extra.get(col, {}).get(method, 1.0)
                row[f"mean_squeeze_N_{sim}"] = extra.get("squeeze", {}).get(mu, 25.0)
            rows.append(row)
    return pd.DataFrame(rows)


def test_agreement_counts_the_discordant_trials():
    m = [True] * 8 + [False] * 4 + [True] * 3
    d = [True] * 8 + [True] * 4 + [False] * 3
    table = _replay({("table1", "pih", 0.385, "robust", 0.6, 0.6): (m, d)})
    row = crosssim.agreement(table).iloc[0]
    assert (row["trials"], row["mujoco"], row["drake"], row["both"]) == (15, 11, 12, 8)
    assert (row["mujoco_only"], row["drake_only"]) == (3, 4)
    assert row["p"] == pytest.approx(binomtest(3, 7, 0.5).pvalue)
    assert row["agree"] == pytest.approx(8 / 15)
    reasons = crosssim.reasons(table)
    drake = reasons[reasons["simulator"] == "drake"].set_index("reason")["trials"]
    assert drake.to_dict() == {"success": 12, "jammed": 3}


def test_base_deviance_is_zero_at_the_papers_rates_and_nan_without_a_row():
    rows = []
    for task, ratio in ROWS:
        k = TABLE1[(task, ratio)][0]
        rows.append(
            dict(study="table1", task=task, chamfer_ratio=ratio, method="base", trials=60)
            | dict(mujoco=3 * k, drake=3 * k)
        )
    agree = pd.DataFrame(rows)
    dev = crosssim.base_deviance(agree)
    assert dev["mujoco"] == pytest.approx(0.0, abs=1e-12) and dev["drake"] == pytest.approx(0.0)
    assert all(math.isnan(v) for v in crosssim.base_deviance(agree.iloc[1:]).values())


def test_each_conclusion_is_tested_alike_in_both_simulators():
    """A constructed replay where robust beats base in MuJoCo (10:0) but not in Drake (1:1),
    the literal cost stops short in both, and the low-μ policy squeezes harder in Drake only."""
    n = 12
    base_m = [False] * 10 + [True] * 2
    robust_m = [True] * n
    base_d = [True] * 6 + [False] * 6
    robust_d = [False] + [True] * 5 + [True] + [False] * 5
    groups = {
        ("table1", "pih", 0.385, "base", 0.6, 0.6): (base_m, base_d),
        ("table1", "pih", 0.385, "robust", 0.6, 0.6): (robust_m, robust_d),
        ("table1", "pih", 0.385, "robust (paper Φ)", 0.6, 0.6): ([False] * n, [False] * n),
    }
    for mu in (0.05, 0.6):
        for eval_mu in (0.05, 0.6):
            groups[("friction", "pih", 0.385, "robust", mu, eval_mu)] = ([True] * n, [True] * n)
    table = _replay(groups, entry_tilt_deg={"robust": 6.0, "base": 0.5})
    table.loc[table["method"] == "robust (paper Φ)", ["reason_mujoco", "reason_drake"]] = (
        "misaligned"
    )
    low = (table["study"] == "friction") & (table["mu"] == 0.05)
    table.loc[low, "mean_squeeze_N_mujoco"] = 20.0  # softer in MuJoCo, harder in Drake
    table.loc[low, "mean_squeeze_N_drake"] = 30.0
    got = crosssim.conclusions(table, {"mujoco": 4.3, "drake": 12.0}).set_index("conclusion")
    expect = {
        "capture law": (True, False),
        "robust beats base": (True, False),
        "tilted entry": (True, True),
        "the literal cost stops short": (True, True),
        "friction: DMP_0.05 squeezes harder": (False, True),
        "friction cross-test": (False, False),
    }
    assert set(got.index) == set(expect)
    for name, holds in expect.items():
        assert (got.loc[name, "holds_mujoco"], got.loc[name, "holds_drake"]) == holds, name
    assert "10:0" in got.loc["robust beats base", "value_mujoco"]
    assert "1:1" in got.loc["robust beats base", "value_drake"]


@needs_drake
def test_a_failed_solve_is_run_again_at_half_the_step():
    """Where SAP gives up, the trial is the finer scene's rollout of the same set points held
    two steps each, read at this scene's steps (the failure forced on the first attempt)."""
    from mcexp.studies.drake import DrakeScene

    scene = DrakeScene("pih")
    controls = np.broadcast_to(scene.u0.ravel(), (40, 4)).copy()
    controls[:, 1::2] -= np.linspace(0.0, 0.01, 40)[:, None]  # the pads move down
    pose = np.array([0.003, 0.0, 0.01])
    calls = []
    real = scene._run

    def failing_once(*args):
        calls.append(1)
        return (True, True) if len(calls) == 1 else real(*args)

    scene._run = failing_once
    traj = scene.rollout(controls, pose)
    fine = scene.finer()
    assert fine.params.timestep == pytest.approx(0.5 * scene.params.timestep)
    direct = fine.rollout(np.repeat(controls, 2, axis=0), pose)
    np.testing.assert_array_equal(traj.z[0], direct.z[0, 1::2])
    np.testing.assert_array_equal(traj.pivots[0], direct.pivots[0, 1::2])
    assert traj.substeps.tolist() == [2] and not traj.solver_failed[0]
    assert not traj.diverged[0]
    unrefined = scene.rollout(controls, pose, refine=0)
    assert unrefined.substeps.tolist() == [1]


@needs_drake
def test_the_straight_insertion_in_drake_obeys_the_capture_law_at_its_ends(tmp_path):
    """At zero offset the straight insertion inserts; past the chamfer (the grid's edge, 1.6
    capture half-widths) it cannot, in Drake as the law says."""
    from mcexp.sim.scene import build_scene

    p = build_scene("pih", chamfer_ratio=0.385).params
    poses = crosssim.capture_poses(p, 3, 1)[[1, 2]]  # δx = 0 and the grid's right edge
    rows = crosssim.drake_trials(p, crosssim.straight_controls(p), poses)
    assert [r["success"] for r in rows] == [True, False]
    assert rows[1]["reason"] in ("jammed", "misaligned")
    assert all(r["substeps"] == 1 and not r["solver_failed"] for r in rows)
    assert rows[0]["mean_squeeze_N"] == pytest.approx(p.kc * p.squeeze, rel=0.05)


def test_mcexp_drake_without_the_extra_says_what_to_install(tmp_path):
    code = (
        "import sys; sys.modules['pydrake'] = None\n"
        "from mcexp.cli import main\n"
        f"main(['drake', '--out', {str(tmp_path / 'out')!r}])\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert proc.returncode == 2, proc.stderr[-2000:]
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("mcexp drake: error: ")
    assert "pip install -e '.[drake]'" in lines[0]
    assert not (tmp_path / "out").exists()


@needs_drake
@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--grid", "1"], "a grid needs >= 2 offsets"),
        (["--trials", "-1"], "trials >= 0"),
        (["nowhere"], "no such folder: nowhere"),
    ],
)
def test_mcexp_drake_refuses_bad_arguments_in_one_line(args, message, tmp_path, capsys):
    from mcexp import cli

    with pytest.raises(SystemExit) as exit_:
        cli.main(["drake", *args, "--out", str(tmp_path / "out")])
    assert exit_.value.code == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0]


@needs_drake
def test_the_tiny_pipelines_drake_stage_replays_every_recorded_trial(tiny_results):
    """The ``drake`` stage at its tiny size: every set-point job's recorded trials are in the
    replay, each group's MuJoCo successes are what its jobs' ``trials.csv`` recorded, the
    capture table's per-row sums are the grid's, and the figures are written."""
    from mcexp.experiment.jobfolder import find_jobs, read_metrics, read_trials

    folder = tiny_results / "drake"
    tables = crosssim.read(folder)
    sweeps = [tiny_results / s for s in ("pih", "mmpih", "pih_paper", "mmpih_paper", "friction")]
    recorded = [
        read_trials(job) for job in find_jobs(sweeps) if read_metrics(job).identity.method != "ppo"
    ]
    replay, agree = tables["replay"], tables["agreement"]
    assert len(replay) == sum(len(t) for t in recorded)
    assert agree["mujoco"].sum() == sum(int(t["success"].astype(bool).sum()) for t in recorded)
    assert agree["trials"].sum() == len(replay)
    assert (agree["both"] + agree["drake_only"] == agree["drake"]).all()
    law = tables["capture_law"].set_index(["simulator", "task", "chamfer_ratio"])
    sums = tables["capture"].groupby(["simulator", "task", "chamfer_ratio"])["success"].sum()
    for key, k in sums.items():
        assert law.loc[key, "grid_successes"] == k
    from conftest import SMALL

    drake = SMALL["drake"]
    assert set(tables["straight"]["trials"]) == {int(drake[drake.index("--trials") + 1])}
    summary = tables["summary"]
    assert set(summary["straight_deviance"]) == {"mujoco", "drake"}
    assert "mcexp drake" in summary["made_by"]
    for name in ("capture", "capture_law", "agreement"):
        assert (folder / "figures" / f"{name}.png").exists(), name
    assert len(tables["conclusions"]) >= 3
