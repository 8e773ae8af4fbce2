"""``mcexp compare A B``: what changed between two sweeps of the same jobs.

Two sweeps that differ in one setting (an optimiser option, a budget, a physics step) are
paired job by job on what defines a job's row and seed (:data:`KEY`: task, chamfer ratio,
method, seed, friction, α4, uncertainty frame), and each pair's held-out trials are paired
trial by trial (the same trials: a job draws them from ``(eval.seed, seed)``, whatever else
changed).  Per row and method it gives the successes of A and of B, the trials B gains and
loses against A with the exact McNemar p-value, and the rollouts, updates, wall time and
incumbent cost of B against A.  Where a job's learning curve records its success on its seed's
fixed validation poses (PPO's jobs), the last curve point's successes of the
:data:`~mcexp.experiment.result.VALIDATION_TRIALS` poses are given for A and B too (a choice
between two settings made on validation poses, the test trials left out of it).  Jobs that
only one side has are listed, not compared.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import pandas as pd

from mcexp.analysis.refusal import refuse, refuse_missing
from mcexp.analysis.report.collect import collect
from mcexp.analysis.stats import mcnemar, paired_discordant
from mcexp.experiment.jobfolder import check_out, read_curve, read_trials, write_csv
from mcexp.experiment.result import VALIDATION_TRIALS

__all__ = ["KEY", "compare", "main", "pair", "summary"]

KEY = ("task", "chamfer_ratio", "method", "seed", "mu", "eval_mu", "alpha4", "frame")
"""What pairs a job of one sweep with a job of the other."""

_ROW = ("task", "chamfer_ratio", "method")
NAN = math.nan


def pair(a: pd.DataFrame, b: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(pairs, unpaired)``: :func:`~mcexp.analysis.report.collect.collect` tables of two sweeps
    joined on :data:`KEY` (columns suffixed ``_a`` and ``_b``), and the jobs only one has."""
    for side, df in (("A", a), ("B", b)):
        twice = df[df.duplicated(list(KEY), keep=False)]
        if not twice.empty:
            raise ValueError(
                f"sweep {side} has several jobs for one {'/'.join(KEY)}: "
                f"{', '.join(twice['path'].head(2))}"
            )
    both = a.merge(b, on=list(KEY), how="outer", suffixes=("_a", "_b"), indicator=True)
    unpaired = both[both["_merge"] != "both"]
    unpaired = unpaired.assign(
        only=unpaired["_merge"].map({"left_only": "A", "right_only": "B"}).astype(str)
    )
    return both[both["_merge"] == "both"].drop(columns="_merge"), unpaired[[*KEY, "only"]]


def last_validation(job: str | Path) -> float:
    """The successes of a job's validation poses at its last curve point that measured them
    (``validation_success`` × :data:`~mcexp.experiment.result.VALIDATION_TRIALS`), NaN where
    its curve has none."""
    curve = read_curve(job)
    if "validation_success" not in curve:
        return NAN
    measured = pd.to_numeric(curve["validation_success"], errors="coerce").dropna()
    return float(round(measured.iloc[-1] * VALIDATION_TRIALS)) if len(measured) else NAN


def compare(a_paths, b_paths) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(per_job, unpaired)``: one row per paired job with both sides' successes, the
    paired trials B gains (``gained``: B succeeds, A fails) and loses, rollouts, updates,
    wall time and incumbent cost."""
    a, b = collect(a_paths), collect(b_paths)
    if a.empty or b.empty:
        raise ValueError(f"no finished jobs under {'A' if a.empty else 'B'}")
    pairs, unpaired = pair(a, b)
    rows = []
    for _, job in pairs.iterrows():
        gained, lost, trials = paired_discordant(
            read_trials(Path(job["path_a"])), read_trials(Path(job["path_b"])), ("A", "B")
        )
        row = {k: job[k] for k in KEY}
        for what in ("success", "rollouts_simulated", "updates", "wall_s", "best_cost"):
            # NaN where neither sweep's jobs have it (an untrained method has no best_cost)
            row[f"{what}_a"], row[f"{what}_b"] = (job.get(f"{what}_{s}", NAN) for s in "ab")
        row |= {"gained": gained, "lost": lost, "trials": trials}
        for side in "ab":
            row[f"validation_{side}"] = last_validation(job[f"path_{side}"])
        row["job_a"], row["job_b"] = job["path_a"], job["path_b"]
        rows.append(row)
    return pd.DataFrame(rows), unpaired


def summary(per_job: pd.DataFrame) -> pd.DataFrame:
    """Per row (task, chamfer ratio, method) and per method over all rows: jobs, successes of
    A and B of the trials, gained, lost, McNemar p, the last validation successes of A and B
    (summed over the jobs; NaN unless every job has them), and B over A for rollouts (sum), updates
    (mean), wall time (sum) and incumbent cost (median of the per-job ratios)."""
    df = per_job.assign(cost_ratio=per_job["best_cost_b"] / per_job["best_cost_a"])

    def agg(g: pd.DataFrame) -> pd.Series:
        gained, lost = int(g["gained"].sum()), int(g["lost"].sum())
        return pd.Series(
            {
                "jobs": len(g),
                "trials": int(g["trials"].sum()),
                "success_a": int(g["success_a"].sum()),
                "success_b": int(g["success_b"].sum()),
                "gained": gained,
                "lost": lost,
                "mcnemar_p": mcnemar(gained, lost),
                "validation_a": g["validation_a"].sum(min_count=len(g)),
                "validation_b": g["validation_b"].sum(min_count=len(g)),
                "rollouts_b_over_a": g["rollouts_simulated_b"].sum()
                / g["rollouts_simulated_a"].sum(),
                "updates_a": g["updates_a"].mean(),
                "updates_b": g["updates_b"].mean(),
                "wall_b_over_a": g["wall_s_b"].sum() / g["wall_s_a"].sum(),
                "cost_b_over_a": g["cost_ratio"].median(),
            }
        )

    rows = [
        {**dict(zip(_ROW, key, strict=True)), **agg(g)}
        for key, g in df.groupby(list(_ROW), sort=False)
    ]
    rows += [
        {"task": "all", "chamfer_ratio": float("nan"), "method": m, **agg(g)}
        for m, g in df.groupby("method", sort=False)
    ]
    return pd.DataFrame(rows)


def main(argv: list[str] | None = None) -> None:
    prog = "mcexp compare"
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n")[0])
    parser.add_argument("a", help="sweep folder A (the reference)")
    parser.add_argument("b", help="sweep folder B (the change)")
    parser.add_argument("--out", default=None, help="write compare.csv and compare_summary.csv")
    args = parser.parse_args(argv)
    check_out(prog, args.out)
    refuse_missing(prog, (args.a, args.b))
    try:
        per_job, unpaired = compare([args.a], [args.b])
    except ValueError as err:
        refuse(prog, str(err))
    if per_job.empty:
        refuse(prog, f"no job of A has a partner in B (paired on {KEY})")
    table = summary(per_job)
    print(f"A = {args.a}, B = {args.b}: {len(per_job)} paired jobs")
    print(table.to_string(index=False, float_format=lambda v: f"{v:.3g}"))
    for _, row in unpaired.iterrows():
        print(f"only in {row['only']}: " + ", ".join(f"{k}={row[k]}" for k in KEY))
    if args.out:
        write_csv(Path(args.out) / "compare.csv", per_job)
        write_csv(Path(args.out) / "compare_summary.csv", table)


if __name__ == "__main__":
    main()
