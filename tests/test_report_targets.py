"""The verdicts (:mod:`mcexp.analysis.report.targets`): the targets on Table I and in the
proxy world met, NOT met or not measured, the flat curves, the ranges that hurt most.

Every expectation is computed here independently (closed forms, hand-made trial outcomes),
not copied from the code under test.
"""

import pandas as pd
from report_helpers import (
    PROXY,
    TRIALS,
    outcomes,
    proxy_outcome,
    proxy_trials,
    write_job,
    write_proxy_jobs,
)

from mcexp.analysis.report.collect import collect
from mcexp.analysis.report.tables import proxy_table, table1
from mcexp.analysis.report.targets import flat_jobs, gap_worst, proxy_targets, table1_targets


def targets_text(tmp_path, robust_flat=False, base_flat=False):
    """pih: two rows; robust 18 of 20 on every seed, base as given per row."""
    base_rows = {0.385: [12, 11, 13], 0.256: [8, 9, 7]}
    for ratio, counts in base_rows.items():
        for seed, k in enumerate(counts):
            write_job(
                tmp_path,
                "pih",
                ratio=ratio,
                method="base",
                seed=seed,
                success=outcomes(k),
                flat=base_flat and seed == 2,
            )
            write_job(
                tmp_path,
                "pih",
                ratio=ratio,
                method="robust",
                seed=seed,
                success=outcomes(18),
                flat=robust_flat and seed == 1,
            )
    t1 = table1(collect([tmp_path]))
    return "\n".join(table1_targets(t1)), t1


def test_targets_met(tmp_path):
    text, t1 = targets_text(tmp_path)
    assert "- met: robust median over seeds >= 16/20" in text
    assert "- met: robust > base on every row with McNemar p < 0.05" in text
    # robust's successes are a superset of base's on every seed: c = 0
    assert list(t1["c"]) == [0, 0] and list(t1["b"]) == [18 * 3 - 36, 18 * 3 - 24]
    assert "- met: no robust training ended with a flat curve" in text
    assert "declines as the chamfer shrinks within each task: yes" in text
    assert "pih yes (0.385: 0.60 → 0.256: 0.40)" in text


def test_targets_not_met(tmp_path):
    text, _ = targets_text(tmp_path, robust_flat=True, base_flat=True)
    assert "- NOT met: no robust training ended with a flat curve" in text
    assert "method=robust,seed=1,task.chamfer_ratio=0.385" in text
    assert "method=base,seed=2,task.chamfer_ratio=0.256" in text
    assert "base 2" in text and "robust 2" in text


def test_targets_not_met_on_a_tie_or_a_weak_median(tmp_path):
    for seed in range(3):
        write_job(tmp_path, "pih", method="base", seed=seed, success=outcomes(15))
        write_job(tmp_path, "pih", method="robust", seed=seed, success=outcomes(15, first=1))
    text = "\n".join(table1_targets(table1(collect([tmp_path]))))
    assert "- NOT met: robust median over seeds >= 16/20" in text
    assert "- NOT met: robust > base on every row" in text
    assert "b:c 3:3, p = 1" in text


def test_flat_jobs_are_listed_whatever_their_study(tmp_path):
    write_job(tmp_path, "pih", method="base", success=outcomes(9), flat=True)
    write_job(tmp_path, "pih", method="robust", success=outcomes(9))
    write_job(
        tmp_path, "stability", method="robust", success=outcomes(9), study="stability", flat=True
    )
    text = "\n".join(flat_jobs(collect([tmp_path])))
    assert "2 of 3" in text
    assert "`pih/frame=target,method=base,seed=0,task.chamfer_ratio=0.385`" in text
    assert "`stability/frame=target,method=robust" in text
    assert "`pih/frame=target,method=robust" not in text


def test_proxy_targets_met_not_met_and_not_measured(tmp_path):
    write_proxy_jobs(tmp_path)
    df = collect([tmp_path])
    text = "\n".join(proxy_targets(proxy_table(df, proxy_trials(df, proxy_outcome))))
    assert "- met: (a) robust > base in the proxy on every row" in text
    assert "- met: (a) the same on the rows the paper tested on hardware (pih 0.128 robust" in text
    # robust_dr 48/60 >= robust 45/60 on pih 0.128, absent on pih 0.385
    assert "- not measured: (b) robust_dr >= robust" in text
    assert "pih 0.385 not measured" in text and "pih 0.128 robust_dr 48/60 vs robust 45/60" in text
    assert "base 48/120 → 39/120" in text  # sim (5+7+3 + 11+12+10) → proxy (12 + 27)
    assert "robust 110/120 → 102/120" in text and "robust_dr 55/60 → 48/60" in text
    assert "took 600 s and 6000 rollouts on average against robust's 200 s and 2000" in text
    assert "(× 3 the time, × 3 the rollouts; rows with both: pih 0.128)" in text

    # robust_dr worse than robust on its row; base as good as robust on pih 0.385
    def worse(job):
        ok = proxy_outcome(job)
        if ok is None:
            return None
        if job["method"] == "robust_dr":
            return outcomes(5)
        if job["chamfer_ratio"] == 0.385 and job["method"] == "base":
            return PROXY[("pih", 0.385)][int(job["seed"])]["robust"]
        return ok

    text = "\n".join(proxy_targets(proxy_table(df, proxy_trials(df, worse))))
    assert "- NOT met: (a) robust > base in the proxy on every row" in text
    assert "pih 0.385 robust 57/60 vs base 57/60, b:c 0:0, p = 1" in text
    assert "- met: (a) the same on the rows the paper tested on hardware" in text
    assert "- NOT met: (b) robust_dr >= robust" in text


def test_the_worst_ranges_keep_ties():
    keys = [("kc", "low", -0.2), ("kc", "high", 0.2), ("latency", "high", 0.02)]
    keys += [("mass", "low", -0.2)]
    changes = [-3, -1, -3, -3]  # three ranges tie for the worst
    gaps = pd.DataFrame(
        {
            "task": "pih",
            "chamfer_ratio": 0.128,
            "method": "robust",
            "seed": 0,
            "key": [k for k, _, _ in keys],
            "level": [lv for _, lv, _ in keys],
            "value": [v for _, _, v in keys],
            "success": [17 + c for c in changes],
            "trials": TRIALS,
            "sim_success": 17,
        }
    )
    assert gap_worst(gaps) == [
        "- pih 0.128 robust (sim 17/20, 1 seed): k_c −20 %: −3; latency 20 ms: −3; mass −20 %: −3"
    ]
