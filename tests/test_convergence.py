"""The convergence study: a shorter training is a longer one's prefix, and the rules' stops."""

import json

import numpy as np
import pandas as pd
import pytest
from conftest import TINY
from hydra import compose, initialize_config_dir

from mcexp.experiment.app import CONF_DIR
from mcexp.experiment.job import run_job
from mcexp.experiment.jobfolder import load_policy, read_trials
from mcexp.studies.convergence import Rule, main, settle_update, stop_update, study, summary

SHORT = [t for t in TINY if not t.startswith("budget.updates")]


def _job(root, updates, *more):
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        overrides = ["+task=pih", *SHORT, f"budget.updates={updates}", "world=proxy", *more]
        cfg = compose("config", overrides=overrides)
    out = root / f"u{updates}{''.join(more)}" / "job"
    run_job(cfg, out)
    return out


@pytest.fixture(scope="module")
def jobs(tmp_path_factory):
    root = tmp_path_factory.mktemp("conv")
    return _job(root, 2), _job(root, 4)


def test_a_shorter_training_is_the_longer_ones_prefix(jobs):
    short, long = jobs
    incumbents = np.load(long / "policy.npz")["incumbents"]
    assert incumbents.shape == (4, load_policy(long)[1].size)
    np.testing.assert_array_equal(incumbents[1], load_policy(short)[1].ravel())
    np.testing.assert_array_equal(incumbents[-1], load_policy(long)[1].ravel())
    a, b = pd.read_csv(short / "curve.csv"), pd.read_csv(long / "curve.csv")
    pd.testing.assert_frame_equal(a, b.iloc[:2])


def test_the_study_tests_a_budget_rule_as_the_shorter_job_did(jobs):
    short, long = jobs
    rules = (Rule("two", updates=2), Rule("four", updates=4), Rule("sooner", updates=1))
    per_job, curves = study([long.parent], rules)
    rows = per_job.set_index("rule")
    assert rows.loc["two", "updates"] == 2 and rows.loc["four", "updates"] == 4
    assert rows.loc["two", "success"] == read_trials(short)["success"].sum()
    assert rows.loc["four", "success"] == read_trials(long)["success"].sum()
    # the proxy yardstick is the job's own proxy trials (it ran with world=proxy)
    assert rows.loc["two", "success_proxy"] == read_trials(short, "proxy")["success"].sum()
    assert rows.loc["four", "success_proxy"] == read_trials(long, "proxy")["success"].sum()
    assert rows.loc["four", "gained_proxy"] == rows.loc["four", "lost_proxy"] == 0
    assert rows.loc["two", "rollouts"] == 2 * (3 + 1) * 2  # (popsize + mean) x S per update
    assert rows["exact"].all()
    assert list(curves["rollouts"]) == [8, 16, 24, 32]
    table = summary(per_job).set_index("rule")
    assert table.loc["two", "rollout_fraction"] == pytest.approx(0.5)
    assert table.loc["four", "gained"] == table.loc["four", "lost"] == 0


def test_rollouts_follow_each_updates_own_count_with_sample_reuse(tmp_path):
    """With PI-BB reusing 1 of its 3 samples, the first update simulates (3 + 1) x S rollouts
    and the later ones (2 + 1) x S; the study, the curve and metrics.json count the same."""
    job = _job(tmp_path, 3, "optimizer.reuse=1")
    curve = pd.read_csv(job / "curve.csv")
    assert list(curve["simulated"]) == [8, 6, 6]  # S = 2 scenarios
    per_job, curves = study([job.parent], (Rule("two", updates=2), Rule("three", updates=3)))
    rows = per_job.set_index("rule")
    assert rows.loc["two", "rollouts"] == 14 and rows.loc["three", "rollouts"] == 20
    assert list(curves["rollouts"]) == [8, 14, 20]
    assert (rows["job_rollouts"] == 20).all()
    metrics = json.loads((job / "metrics.json").read_text())
    tested = len(read_trials(job)) + len(read_trials(job, "proxy"))
    assert metrics["rollouts_simulated"] == 20 + 2 + tested  # + the final policy on S


def test_stop_update_follows_the_training_loop():
    sigma = 0.95 ** np.arange(40)
    best = np.r_[np.linspace(100, 50, 20), np.full(20, 50.0)]
    curve = [
        {"mean_total": 100.0, "best_total": b, "sigma": s} for b, s in zip(best, sigma, strict=True)
    ]
    # flat from update 20: patience 5 sees no change first after update 25 (and sigma is free)
    assert stop_update(curve, Rule("a", tol=1e-3, patience=5, shrunk=1.0)) == 25
    # sigma must also reach 25 % of its start: update k has 0.95^(k - 1), <= 0.25 from k = 29
    assert stop_update(curve, Rule("b", tol=1e-3, patience=5, shrunk=0.25)) == 29
    assert stop_update(curve, Rule("c", updates=12)) == 12
    assert stop_update(curve[:22], Rule("d", tol=1e-3, patience=5, shrunk=1.0)) is None


def test_settle_update():
    assert settle_update([10.0, 5.0, 2.0, 1.04, 1.0]) == 4
    assert settle_update([1.0, 1.0]) == 1
    assert settle_update([1.0, 2.0, 1.0]) == 3


def test_bad_folders_are_refused_in_one_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as err:
        main([str(tmp_path / "nope")])
    assert err.value.code == 2
    assert capsys.readouterr().err.strip().count("\n") == 0
    with pytest.raises(SystemExit):
        main([str(tmp_path)])
    assert "no jobs" in capsys.readouterr().err


def test_decided_after_counts_the_steps_past_a_lost_grasp():
    from types import SimpleNamespace

    from mcexp.sim.rollout import MAX_SPEED
    from mcexp.studies.bench import decided_after

    # two rollouts of 10 steps: one loses its grasp at step 7 (1-based), one diverges at 3
    lay = SimpleNamespace(qvel=slice(0, 2), watched=np.array([0, 1]))
    state = np.zeros((2, 10, 2))
    state[1, 2:, 1] = 2 * MAX_SPEED
    slip = np.zeros((2, 10, 2))
    slip[0, 6:, 0] = 0.05
    traj = SimpleNamespace(state=state, slip=slip)
    assert decided_after(SimpleNamespace(_layout=lay), traj) == pytest.approx((3 + 7) / 20)


def test_table1_estimate_sums_the_table_rows_rollouts():
    from mcexp.studies.bench import table1_estimate

    conv = pd.DataFrame(
        {
            "job": ["a", "b", "c", "a", "b", "c"],
            "study": ["table1", "table1", "table1", "table1", "table1", "training"],
            "task": ["pih", "mmpih", "thin"] * 2,
            "rule": ["x"] * 3 + ["y"] * 3,
            "rollouts": [600, 300, 10_000, 60, 30, 1],
        }
    )
    table = table1_estimate(conv, s_per_rollout=0.1).set_index("rule")
    assert table.loc["x", "rollouts"] == 900 and table.loc["y", "rollouts"] == 90
    assert table.loc["x", "minutes"] == pytest.approx(900 * 0.1 / 60)
    assert table.loc["x", "jobs"] == 2


def test_table1_against_before_is_the_ratio_of_the_two_settings_times():
    from mcexp.studies.bench import table1_against_before

    table = pd.DataFrame({"rule": ["full", "fast", "other"], "rollouts": [1000, 400, 50]})
    # 400 rollouts at 2 ms each against 1000 at 5 ms each
    assert table1_against_before(table, 0.002, 0.005) == pytest.approx(800 / 5000)
    legacy = table.replace({"rule": {"full": "default"}})
    assert table1_against_before(legacy, 0.002, 0.005) == pytest.approx(800 / 5000)
    assert np.isnan(table1_against_before(table[table["rule"] != "fast"], 0.002, 0.005))


def test_rollout_curves_plot_each_robust_job_with_its_settling_point():
    from mcexp.analysis.plots import training

    jobs = pd.DataFrame(
        {
            "job": ["p/a", "p/b", "p/c", "m/d"],
            "task": ["pih", "pih", "pih", "mmpih"],
            "method": ["robust", "robust", "base", "robust"],
            "optimizer": ["pibb", "cmaes", "pibb", "pibb"],
            "chamfer_ratio": [0.385, 0.385, 0.385, 0.128],
            "best_settles_at": [2, 3, 1, 1],
        }
    )
    curves = pd.concat(
        [
            pd.DataFrame(
                {"update": [1, 2, 3], "rollouts": [336, 672, 1008], "best_total": [9.0, 5, 4.9]}
            ).assign(job=j)
            for j in jobs["job"]
        ]
    )
    fig = training.rollout_curves(curves, jobs)
    pih, mmpih = fig.axes
    # two robust pih jobs, a curve and a dot each; the base job is left out
    assert len(pih.lines) == 4 and len(mmpih.lines) == 2
    dot = pih.lines[1]
    assert dot.get_xdata()[0] == pytest.approx(0.672) and dot.get_ydata()[0] == 5.0
    assert pih.get_xlabel() == "rollouts simulated (thousands)"
    assert pih.get_title().startswith("pih: robust training")
    assert {t.get_text() for t in pih.get_legend().get_texts()} == {
        "pibb, chamfer 0.385",
        "cmaes, chamfer 0.385",
    }


def test_the_budget_files_are_the_studys_full_and_fast_rules():
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    from mcexp.experiment.app import CONF_DIR as conf
    from mcexp.studies.convergence import RULES

    rules = {r.name: r for r in RULES}
    for name in ("full", "fast"):
        with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
            cfg = compose("config", overrides=["+task=pih", f"budget={name}"])
        values = OmegaConf.to_container(cfg.budget)  # the file over its schema
        rule = rules[name]
        assert values == {
            "updates": rule.updates,
            "tol": rule.tol,
            "patience": rule.patience,
            "shrunk": rule.shrunk,
        }
    with initialize_config_dir(config_dir=str(conf), version_base="1.3"):
        default = compose("config", overrides=["+task=pih", "method=base"])  # budget=fixed
        fast = compose("config", overrides=["+task=pih", "budget=fast"])
        full = compose("config", overrides=["+task=pih", "budget=full"])
        stability = compose("config", overrides=["+experiment=stability"])
    # the default never stops early: its updates are all it runs (patience as long)
    assert default.budget.updates == default.budget.patience == 24
    assert fast.budget.shrunk == 1.0 and fast.budget.patience == 5
    assert full.budget.shrunk == 0.25 and full.budget.patience == 10
    # the stability study's long search keeps the full budget's patience
    assert stability.budget.patience == 10 and stability.budget.updates == 100


def test_a_fast_budget_stops_a_training_as_its_rule_says(tmp_path):
    from mcexp.experiment.jobfolder import read_metrics

    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose(
            "config",
            overrides=[
                "+task=pih",
                *SHORT,
                "budget.updates=12",
                "budget.tol=0.5",
                "budget.patience=2",
            ]
            + ["budget.shrunk=1.0"],
        )
    run_job(cfg, tmp_path / "job")
    curve = pd.read_csv(tmp_path / "job" / "curve.csv").to_dict("records")
    rule = Rule("x", updates=12, tol=0.5, patience=2, shrunk=1.0)
    assert read_metrics(tmp_path / "job").training.updates == len(curve)
    # the job ran exactly as long as the study says the rule would, from its own curve
    assert stop_update(curve, rule) == len(curve) < 12
