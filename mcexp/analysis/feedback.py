"""What the pads measure during an open-loop trial, and how early it tells the trials that
will fail from those that will succeed: the measurements behind the design note "What
closed-loop feedback could add" (chapter ``notebooks/12_baselines.md``).

An open-loop plan fixes the set points ``u(t)`` before the trial; a feedback policy could act
on what the pads' impedance controllers measure: their pivots ``p_i(t)`` and the spring force
``k_c (u_i − p_i)`` (the pad-object force in quasi-static contact, damping left out).  Read
from each job's saved test-trial frames (``frames.npz``, 25 a second) and outcomes
(``trials.csv``), nothing simulated.  A job is one policy on its 20 trials; the seeds of a
row train different policies, so trials are compared only within a job (a policy's own
trials differ only by the hole) and the comparisons pooled over the row's seeds.  Per
(Table I row, method) whose jobs' trials both succeed and fail, and per frame:

- ``auc``: the probability that a failing trial's pads have descended less than a
  succeeding one's of the same job (the mean pivot height above its start; Mann-Whitney's
  AUC over the job's failure-success pairs, pooled over jobs, ties half);
- ``r2_offset``: how much of the hole's lateral offset (``dx_mm``) a linear fit predicts on
  trials it was not fitted to (leave-one-out R², 0 where it predicts no better than the job's
  mean), from the two pivots' displacements (four numbers), with an intercept per job.

Within a job the spring forces add nothing to the positions: the set points ``u(t)`` are the
plan's, the same in every trial, so ``k_c (u − p)`` ranks and fits exactly as ``p`` does (the
pads' pushing down harder *is* their having descended less).  The signal and its direction
are declared here, before any data: an AUC of 0.5 is chance, 1 a perfect early warning.

What this does not measure: whether a policy acting on
the warning would then insert the peg (no closed-loop policy is simulated).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from mcexp.experiment.jobfolder import has_frames, read_config, read_frames, read_trials

__all__ = [
    "COLUMNS",
    "LEVEL",
    "SUMMARY",
    "auc",
    "earliest",
    "in_words",
    "loo_r2",
    "measurements",
    "separation",
    "summary",
]

LEVEL = 0.9
"""An AUC at or above this, from some time to the end, counts as telling the trials apart."""
COLUMNS = ("task", "chamfer_ratio", "method", "jobs", "time_s", "trials", "failures")
COLUMNS += ("varied", "auc", "r2_offset")
"""The columns of :func:`separation` (also of an empty one)."""
SUMMARY = ("task", "chamfer_ratio", "method", "jobs", "trials", "failures", "horizon_s")
SUMMARY += ("first_contact_s", "tells_at_s", "lead_s", "auc_end", "r2_offset_then")
SUMMARY += ("best_r2_offset", "best_r2_at_s")
"""The columns of :func:`summary`."""
_FLAT = 1e-6
"""Measurements (mm, N) that vary less than this across trials carry no information."""


def auc(fail: np.ndarray, success: np.ndarray) -> tuple[float, int]:
    """``(favourable, pairs)``: over every (failing, succeeding) pair, the count of those
    where the failing trial's value is larger (ties count half), and the number of pairs."""
    fail, success = np.asarray(fail, dtype=float), np.asarray(success, dtype=float)
    diff = fail[:, None] - success[None, :]
    return float(np.sum((diff > 0) + 0.5 * (diff == 0))), diff.size


def loo_r2(x: np.ndarray, y: np.ndarray, groups: np.ndarray) -> float:
    """Leave-one-out R² of the least-squares fit of ``y (n,)`` on ``x (n, m)`` with an
    intercept per group (``groups (n,)``): ``max(0, 1 − PRESS / Σ (y − ȳ_group)²)``, PRESS
    from the hat matrix (0: predicts no better than each group's mean); columns that do not
    vary are dropped first; NaN where one trial alone fixes a coefficient."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    labels = np.unique(groups)
    dummies = (np.asarray(groups)[:, None] == labels[None, :]).astype(float)
    varied = x[:, x.std(axis=0) > _FLAT]
    design = np.column_stack([dummies, varied])
    hat = design @ np.linalg.pinv(design)
    residual = y - hat @ y
    leverage = np.diag(hat)
    if np.any(leverage > 1 - 1e-6):  # a trial alone fixes a coefficient: no fair prediction
        return float("nan")
    means = dummies @ (dummies.T @ y / dummies.sum(axis=0))
    total = np.sum((y - means) ** 2)
    if not total > 0:
        return float("nan")
    return max(0.0, float(1 - np.sum((residual / (1 - leverage)) ** 2) / total))


def measurements(job: str | Path) -> dict[str, np.ndarray]:
    """A job's test trials as its pads measure them: ``time (F,)`` (s), ``pivots (B, F, 4)``
    relative to the start (mm), ``force (B, F, 4)`` the spring forces ``k_c (u − p)`` (N),
    ``success (B,)`` and ``dx_mm (B,)`` (the hole's lateral offset)."""
    frames, trials, cfg = read_frames(job), read_trials(job), read_config(job)
    pivots, controls = frames["pivots"], frames["controls"]
    order = trials.sort_values("trial")
    return {
        "time": (frames["steps"] + 1) * float(cfg.physics.timestep),
        "pivots": ((pivots - pivots[:, :1]) * 1e3).reshape(*pivots.shape[:2], 4),
        "force": (float(cfg.physics.kc) * (controls - pivots)).reshape(*pivots.shape[:2], 4),
        "success": order["success"].to_numpy(dtype=bool),
        "dx_mm": order["dx_mm"].to_numpy(dtype=float),
    }


def _frame(parts: list[dict], f: int) -> dict:
    """One frame's numbers of a group's jobs (``parts``: their :func:`measurements`)."""
    favourable = pairs = 0.0
    varied = False
    for m in parts:
        ok = m["success"]
        height = m["pivots"][:, f, [1, 3]].mean(axis=-1)
        more, n = auc(height[~ok], height[ok])
        favourable, pairs = favourable + more, pairs + n
        varied |= bool((m["pivots"][:, f].std(axis=0) > _FLAT).any())
    x = np.concatenate([m["pivots"][:, f] for m in parts])
    y = np.concatenate([m["dx_mm"] for m in parts])
    groups = np.concatenate([np.full(len(m["dx_mm"]), i) for i, m in enumerate(parts)])
    return {
        "varied": varied,
        "auc": favourable / pairs if pairs else np.nan,
        "r2_offset": loo_r2(x, y, groups),
    }


def separation(jobs: pd.DataFrame, least: int = 2) -> pd.DataFrame:
    """Per (task, chamfer ratio, method) of ``jobs`` (a table with ``task``,
    ``chamfer_ratio``, ``method`` and ``path``, e.g. :func:`mcexp.analysis.baselines.job_table`'s)
    whose jobs hold at least ``least`` successes and ``least`` failures in jobs with both, and
    per frame: ``time_s``, ``trials``, ``failures`` (of those jobs), ``varied`` (whether any
    measurement differs across a job's trials: the hole has made itself felt), ``auc``,
    ``r2_offset``."""
    rows = []
    for (task, ratio, method), group in jobs.groupby(
        ["task", "chamfer_ratio", "method"], sort=False
    ):
        parts = [measurements(p) for p in group["path"] if has_frames(p)]
        parts = [m for m in parts if 0 < m["success"].sum() < len(m["success"])]
        if not parts or any(not np.array_equal(m["time"], parts[0]["time"]) for m in parts):
            continue
        ok = np.concatenate([m["success"] for m in parts])
        if ok.sum() < least or (~ok).sum() < least:
            continue
        for f, t in enumerate(parts[0]["time"]):
            rows.append(
                {
                    "task": task,
                    "chamfer_ratio": ratio,
                    "method": method,
                    "jobs": len(parts),
                    "time_s": float(t),
                    "trials": len(ok),
                    "failures": int((~ok).sum()),
                    **_frame(parts, f),
                }
            )
    return pd.DataFrame(rows, columns=list(COLUMNS))


def earliest(times, values, level: float = LEVEL) -> float:
    """The first time from which ``values`` stay at or above ``level`` to the end (NaN if
    they end below it)."""
    values = np.asarray(values, dtype=float)
    below = np.flatnonzero(~(values >= level))
    if below.size and below[-1] == len(values) - 1:
        return float("nan")
    return float(np.asarray(times)[below[-1] + 1 if below.size else 0])


def summary(sep: pd.DataFrame, level: float = LEVEL) -> pd.DataFrame:
    """Per group of :func:`separation`: its trials and failures, the first moment the trials'
    measurements differ at all (``first_contact_s``: before it the hole has touched the peg
    in no trial, and every trial measures the same), the earliest time each signal tells the
    failures apart (AUC ≥ ``level`` to the end) and how long before the end that is, the AUC
    at the end, the leave-one-out R² of the hole's offset at that moment, and its best over
    the trial (and when: a maximum over frames, so an optimistic figure)."""
    rows = []
    for key, g in sep.groupby(["task", "chamfer_ratio", "method"], sort=False):
        t = g["time_s"].to_numpy()
        moved = np.flatnonzero(g["varied"].to_numpy())
        tells = earliest(t, g["auc"], level)
        best = g["r2_offset"].idxmax() if g["r2_offset"].notna().any() else None
        rows.append(
            {
                **dict(zip(("task", "chamfer_ratio", "method"), key, strict=True)),
                "jobs": int(g["jobs"].iloc[0]),
                "trials": int(g["trials"].iloc[0]),
                "failures": int(g["failures"].iloc[0]),
                "horizon_s": float(t[-1]),
                "first_contact_s": float(t[moved[0]]) if moved.size else np.nan,
                "tells_at_s": tells,
                "lead_s": float(t[-1]) - tells,
                "auc_end": float(g["auc"].iloc[-1]),
                "r2_offset_then": float(g["r2_offset"].to_numpy()[t == tells][0])
                if np.isfinite(tells)
                else np.nan,
                "best_r2_offset": np.nan if best is None else float(g.loc[best, "r2_offset"]),
                "best_r2_at_s": np.nan if best is None else float(g.loc[best, "time_s"]),
            }
        )
    return pd.DataFrame(rows, columns=list(SUMMARY))


def in_words(early: pd.DataFrame, level: float = LEVEL) -> str:
    """:func:`summary`'s table in a paragraph: which groups tell their failing trials apart,
    when (after the first contact, before the end), and how much of the hole's offset the
    pads' positions then predict (the median over those groups)."""
    if early.empty:
        return "No row has a policy whose trials both succeed and fail: nothing to tell apart."
    told = early.dropna(subset=["tells_at_s"])
    if told.empty:
        return f"No group's AUC stays at or above {level:g} before the end."
    each = ", ".join(
        f"{r.task} {r.chamfer_ratio:g} {r.method} at {r.tells_at_s:.2f} s "
        f"({r.tells_at_s - r.first_contact_s:.2f} s after the first contact, "
        f"{r.lead_s:.2f} s before the end)"
        for r in told.itertuples()
    )
    return (
        f"Of {len(early)} groups, {len(told)} tell their failing trials apart (AUC ≥ "
        f"{level:g} from then to the end): {each}. At that moment a linear fit of the pads' "
        f"positions predicts a fraction {told['r2_offset_then'].median():.2f} of the variance "
        "of the hole's lateral offset (median over those groups; leave-one-out R²)."
    )
