"""Samples per update at a fixed budget: the rule that picks one option or keeps the default.

The ``samples`` stage trains every Table I robust job with the same number of training
rollouts split into more, smaller PI-BB updates, and measures each incumbent on its seed's
validation poses (``mcexp validation``).  :func:`verdicts` applies the rule written before
those runs: the option with the most validation successes after its last update replaces
the default only if it also beats the default paired by row and seed (Wilcoxon signed-rank
over the jobs, one-sided, p below :data:`ALPHA`).  Only validation poses enter: the held-out
trials are never read.
"""

from __future__ import annotations

import pandas as pd

from mcexp.analysis.stats import signed_rank_greater

__all__ = ["ALPHA", "JOB", "last_update", "verdicts"]

ALPHA = 0.05
"""The one-sided level an option must beat the default at, paired over the jobs."""

JOB = ("task", "chamfer_ratio", "seed")
"""What pairs an option's job with the default's: its Table I row and training seed."""


def last_update(curves: pd.DataFrame, method: str = "robust") -> pd.DataFrame:
    """One row per ``method`` job of a ``validation.csv`` table: its :data:`JOB` key, its
    last update, the rollouts simulated to reach it and its validation successes there."""
    rows = curves[curves["method"] == method]
    if rows.empty:
        have = sorted(set(curves["method"]))
        raise ValueError(f"no {method!r} curves in the validation table: it has {have}")
    last = rows.loc[rows.groupby(list(JOB))["update"].idxmax()]
    return last[[*JOB, "update", "rollouts", "successes", "trials"]].reset_index(drop=True)


def verdicts(default: pd.DataFrame, options: dict[str, pd.DataFrame]) -> pd.DataFrame:
    """One row per option of ``options`` (name → its ``validation.csv`` table) against the
    ``default``'s: updates and rollouts per job, validation successes after the last update
    (theirs and the default's on the same jobs), the jobs it does better, worse and level
    on, the one-sided Wilcoxon p that it beats the default (1 where no job differs),
    ``most`` (it has the most successes of the options; the first listed wins a tie) and
    ``replaces`` (``most`` and p < :data:`ALPHA`).  Every option must hold the default's
    jobs, no more and no fewer, so that the totals compare like with like."""
    base = last_update(default).set_index(list(JOB))
    rows = []
    for name, curves in options.items():
        mine = last_update(curves).set_index(list(JOB))
        if set(mine.index) != set(base.index):
            missing = sorted(set(base.index) - set(mine.index))
            extra = sorted(set(mine.index) - set(base.index))
            raise ValueError(
                f"option {name!r} does not hold the default's jobs: "
                f"missing {missing}, extra {extra}"
            )
        diff = (mine["successes"] - base.loc[mine.index, "successes"]).to_numpy(dtype=float)
        p = signed_rank_greater(diff)
        rows.append(
            {
                "option": name,
                "updates": int(mine["update"].max()),
                "rollouts": int(mine["rollouts"].max()),
                "successes": int(mine["successes"].sum()),
                "trials": int(mine["trials"].sum()),
                "default_successes": int(base["successes"].sum()),
                "better": int((diff > 0).sum()),
                "worse": int((diff < 0).sum()),
                "level": int((diff == 0).sum()),
                "p": p,
            }
        )
    table = pd.DataFrame(rows)
    if table.empty:
        return table.assign(most=pd.Series(dtype=bool), replaces=pd.Series(dtype=bool))
    table["most"] = table.index == table["successes"].idxmax()
    table["replaces"] = table["most"] & (table["p"] < ALPHA)
    return table
