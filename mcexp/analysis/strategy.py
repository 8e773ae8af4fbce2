"""What a trained policy does on its test trials: its strategy, read from ``trials.csv``.

The paper says its robust DMPs "slide along one side and insert compliantly".  Three numbers
per trial (written by :func:`mcexp.experiment.evaluate.trial_rows`) tell whether a policy
does: the object's tilt from its hole when a peg's corner first comes down to the fixture
(``entry_tilt_deg``: a straight insertion meets it square, a policy that slides in from one
side tilted), how far the tips travel across the hole's axis over the trial
(``lateral_travel_mm``: a straight insertion travels only the hole's offset) and the object's
largest rotation from its start (``max_rotation_deg``).  :func:`strategy_table` gives them
per job, over its trials and over its successes alone.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from mcexp.analysis.baselines import method_label
from mcexp.experiment.jobfolder import find_jobs, read_config, read_metrics, read_trials

__all__ = ["STRATEGY", "median_abs", "strategy_table", "summary"]

STRATEGY = ("entry_tilt_deg", "lateral_travel_mm", "max_rotation_deg")
"""The trials' columns a strategy is read from (a folder older than a column has NaN)."""


def median_abs(values) -> float:
    """The median magnitude of the finite ``values`` (NaN where none is): a strategy
    column's summary, whichever side of the bore a trial came in from."""
    values = np.abs(np.asarray(values, dtype=float))
    values = values[np.isfinite(values)]
    return float(np.median(values)) if values.size else float("nan")


def strategy_table(paths) -> pd.DataFrame:
    """One row per finished job under ``paths``: task, chamfer ratio, method (as the
    baselines table labels it), seed, successes and trials, and per strategy column the
    median of its magnitude over all test trials and over the successes (``*_success``), and
    the largest rotation of any trial (``max_rotation_deg_max``)."""
    rows = []
    for job in find_jobs(paths):
        m, cfg = read_metrics(job), read_config(job)
        trials = read_trials(job)
        for column in STRATEGY:
            if column not in trials:
                trials[column] = np.nan
        won = trials[trials["success"].astype(bool)]
        row = {
            "task": m.identity.task,
            "chamfer_ratio": m.setting.chamfer_ratio,
            "method": method_label(m.identity.method, m.identity.optimizer, cfg),
            "seed": m.identity.seed,
            "success": int(trials["success"].astype(bool).sum()),
            "trials": len(trials),
        }
        for column in STRATEGY:
            row[column] = median_abs(trials[column])
            row[f"{column}_success"] = median_abs(won[column])
        rotation = trials["max_rotation_deg"].to_numpy(dtype=float)
        finite = rotation[np.isfinite(rotation)]
        row["max_rotation_deg_max"] = float(finite.max()) if finite.size else float("nan")
        rows.append(row)
    columns = ["task", "chamfer_ratio", "method", "seed"]
    table = pd.DataFrame(rows)
    return table.sort_values(columns).reset_index(drop=True) if len(table) else table


def summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per row and method, over the seeds: successes (sum of trials), and the median over the
    seeds of each strategy column's median (the successes' where there are any)."""
    keys = ["task", "chamfer_ratio", "method"]
    agg = {"success": "sum", "trials": "sum", "max_rotation_deg_max": "max"}
    agg |= {f"{c}_success": "median" for c in STRATEGY}
    out = table.groupby(keys, sort=False).agg(agg).reset_index()
    return out.rename(columns={f"{c}_success": c for c in STRATEGY})
