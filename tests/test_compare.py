"""Two sweeps of the same jobs compared job by job and trial by trial."""

import pytest
from report_helpers import outcomes, write_job
from scipy.stats import binomtest

from mcexp.analysis.compare import compare, main, summary


def _sweeps(root):
    """A: base seeds 0 and 1, robust seed 0; B: the same jobs with other outcomes, costs and
    rollouts, and one more (base seed 2) that A lacks."""
    a = {("base", 0): outcomes(10), ("base", 1): outcomes(6), ("robust", 0): outcomes(18)}
    b = {
        ("base", 0): outcomes(12, first=5),  # gains trials 10-16, loses 0-4
        ("base", 1): outcomes(6),
        ("robust", 0): outcomes(18),
        ("base", 2): outcomes(3),
    }
    for sweep, jobs, scale in (("a", a, 1.0), ("b", b, 0.5)):
        for (method, seed), ok in jobs.items():
            extra = {
                "updates": 10 + seed,
                "rollouts_simulated": int(1000 * (seed + 1) * scale),
                "wall_s": 100.0 * scale,
                "best_cost": 4.0 * (1 + scale) / 2,
            }
            write_job(root, sweep, method=method, seed=seed, success=ok, extra=extra)
    return root / "a", root / "b"


def test_pairs_jobs_and_trials(tmp_path):
    a, b = _sweeps(tmp_path)
    per_job, unpaired = compare([a], [b])
    assert len(per_job) == 3
    assert unpaired[["method", "seed", "only"]].values.tolist() == [["base", 2, "B"]]
    one = per_job.set_index(["method", "seed"]).loc[("base", 0)]
    assert (one["gained"], one["lost"], one["trials"]) == (7, 5, 20)
    table = summary(per_job).set_index(["task", "method"])
    base = table.loc[("pih", "base")]
    assert (base["success_a"], base["success_b"]) == (16, 18)
    assert base["mcnemar_p"] == pytest.approx(binomtest(7, 12, 0.5).pvalue)
    assert base["rollouts_b_over_a"] == pytest.approx((500 + 1000) / (1000 + 2000))
    assert base["cost_b_over_a"] == pytest.approx(3.0 / 4.0)
    assert base["wall_b_over_a"] == pytest.approx(0.5)
    assert table.loc[("all", "robust"), "gained"] == table.loc[("all", "robust"), "lost"] == 0


def test_the_command_prints_the_table_and_refuses_bad_folders(tmp_path, capsys):
    a, b = _sweeps(tmp_path)
    main([str(a), str(b), "--out", str(tmp_path / "out")])
    out = capsys.readouterr().out
    assert "3 paired jobs" in out and "only in B: task=pih" in out
    assert (tmp_path / "out" / "compare_summary.csv").exists()
    for args, message in (
        ([str(a), str(tmp_path / "nope")], "no such folder"),
        ([str(a), str(tmp_path / "out")], "no finished jobs under B"),
    ):
        with pytest.raises(SystemExit) as err:
            main(args)
        assert err.value.code == 2
        lines = capsys.readouterr().err.strip().splitlines()
        assert len(lines) == 1 and message in lines[0]


def test_last_validation_successes_are_paired_where_the_curves_record_them(tmp_path):
    import math

    import pandas as pd

    from mcexp.experiment.result import VALIDATION_TRIALS

    a, b = _sweeps(tmp_path)
    # base's jobs record their validation success at each curve point (as PPO's do), the last
    # point's a NaN where a curve point did not measure it; robust's do not
    last = {("a", 0): 0.35, ("a", 1): 0.5, ("b", 0): 0.6, ("b", 1): 0.05}
    for (sweep, seed), value in last.items():
        path = tmp_path / sweep / f"frame=target,method=base,seed={seed},task.chamfer_ratio=0.385"
        curve = pd.read_csv(path / "curve.csv")
        curve["validation_success"] = [0.9, 0.1, 0.2, value, float("nan")]
        curve.to_csv(path / "curve.csv", index=False)
    per_job, _ = compare([a], [b])
    rows = per_job.set_index(["method", "seed"])
    for seed in (0, 1):
        got = rows.loc[("base", seed), ["validation_a", "validation_b"]].tolist()
        assert got == [last["a", seed] * VALIDATION_TRIALS, last["b", seed] * VALIDATION_TRIALS]
    assert math.isnan(rows.loc[("robust", 0), "validation_a"])
    table = summary(per_job).set_index(["task", "method"])
    assert table.loc[("pih", "base"), "validation_a"] == round((0.35 + 0.5) * VALIDATION_TRIALS)
    assert table.loc[("pih", "base"), "validation_b"] == round((0.6 + 0.05) * VALIDATION_TRIALS)
    assert math.isnan(table.loc[("pih", "robust"), "validation_b"])
