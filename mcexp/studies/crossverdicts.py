"""The capture law's arithmetic and the project's conclusions, each tested the same way on
MuJoCo's and on Drake's outcomes (:func:`conclusions`), for ``mcexp drake``
(:mod:`mcexp.studies.crosssim`).

:func:`law` is the straight insertion's rate under the camera's error, :func:`curve_rate` a
capture curve's and :func:`capture_edges` its ends.  :func:`agreement`, :func:`reasons`,
:func:`base_deviance` and the verdicts read the replay table (one row per trial,
``<column>_mujoco`` and ``<column>_drake``, :func:`mcexp.studies.crosssim.replay`) and the
straight insertion's deviances; nothing here simulates.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from mcexp.analysis.baselines import PAPER_COST
from mcexp.analysis.predictions import CHI2_5DF_95, deviance
from mcexp.analysis.stats import ALPHA, mcnemar
from mcexp.analysis.strategy import median_abs
from mcexp.studies.probe import ROWS

__all__ = [
    "GROUP",
    "SIMULATORS",
    "agreement",
    "base_deviance",
    "capture_edges",
    "capture_table",
    "conclusions",
    "curve_rate",
    "law",
    "reasons",
]

SIMULATORS = ("mujoco", "drake")
EDGES = ("edge_lo_mm", "edge_hi_mm")
"""The capture law table's columns of a curve's capture edges (:func:`capture_edges`)."""
GROUP = ("study", "task", "chamfer_ratio", "method", "mu", "eval_mu")
"""The keys of a group of jobs in the agreement table (one group: a row's seeds)."""


def law(chamfer: float, sigma: float) -> float:
    """The capture law's success rate ``P = 2Φ(c/σ) − 1 = erf(c / (σ√2))``: the chance that
    an entrance offset ``δx ~ N(0, σ²)`` lies within the chamfer ``c``."""
    return math.erf(chamfer / (sigma * math.sqrt(2.0)))


def curve_rate(dx, success, sigma: float) -> float:
    """A capture curve's success rate under ``δx ~ N(0, σ²)``: each grid point's success
    weighted by the normal's mass over its cell (cells between midpoints, the outer ones half
    a step wide; past the grid counts as failure)."""
    dx = np.asarray(dx, dtype=float)
    order = np.argsort(dx)
    dx, s = dx[order], np.asarray(success, dtype=float)[order]
    step = np.diff(dx)
    edges = np.concatenate([[dx[0] - step[0] / 2], dx[:-1] + step / 2, [dx[-1] + step[-1] / 2]])
    cdf = np.array([0.5 * (1 + math.erf(e / (sigma * math.sqrt(2)))) for e in edges])
    return float(np.sum(s * np.diff(cdf)))


def capture_edges(dx, success) -> tuple[float, float]:
    """The ends ``(lo, hi)`` of the run of successes that holds the grid point nearest
    ``δx = 0`` (NaN, NaN where that point fails)."""
    dx = np.asarray(dx, dtype=float)
    order = np.argsort(dx)
    dx, s = dx[order], np.asarray(success, dtype=bool)[order]
    i = int(np.argmin(np.abs(dx)))
    if not s[i]:
        return math.nan, math.nan
    lo = hi = i
    while lo > 0 and s[lo - 1]:
        lo -= 1
    while hi < len(s) - 1 and s[hi + 1]:
        hi += 1
    return float(dx[lo]), float(dx[hi])


def capture_table(law_table: pd.DataFrame) -> pd.DataFrame:
    """The capture law as a reader's table, one line per Table I row: the chamfer ``c``, the
    half-width ``c + clearance/2``, each simulator's capture edges ("no capture" where its
    straight insertion fails at ``δx = 0``), the law's ``P`` and each simulator's curve ``P``
    (``law_table``: :func:`mcexp.studies.crosssim.capture_law`'s rows)."""
    keys = ["task", "chamfer_ratio", "chamfer_mm", "half_width_mm", "law"]
    rows = []
    for key, g in law_table.groupby(keys, sort=False):
        by_sim = g.set_index("simulator")
        row = dict(zip(keys, key, strict=True))
        line = {
            "row": f"{row['task']} {row['chamfer_ratio']:g}",
            "c (mm)": f"{row['chamfer_mm']:.1f}",
            "c + clearance/2": f"{row['half_width_mm']:.1f}",
        }
        for sim, name in zip(SIMULATORS, ("MuJoCo", "Drake"), strict=True):
            lo, hi = (by_sim.at[sim, k] if sim in by_sim.index else math.nan for k in EDGES)
            line[f"{name} edges (mm)"] = (
                "no capture" if math.isnan(lo) else f"{lo:+.1f} … {hi:+.1f}"
            )
        line["law P"] = f"{row['law']:.2f}"
        for sim, name in zip(SIMULATORS, ("MuJoCo", "Drake"), strict=True):
            rate = by_sim.at[sim, "curve_rate"] if sim in by_sim.index else math.nan
            line[f"{name} curve P"] = "–" if math.isnan(rate) else f"{rate:.2f}"
        rows.append(line)
    return pd.DataFrame(rows)


def agreement(table: pd.DataFrame) -> pd.DataFrame:
    """Per group (:data:`GROUP`): trials, seeds, successes in each simulator, the trials where
    both or one succeed (``mujoco_only``: MuJoCo's success that Drake fails), the exact
    McNemar p of the disagreements, the share that agree, and per simulator the medians of
    the strategy's magnitudes over the trials and the mean squeeze."""
    rows = []
    for key, g in table.groupby(list(GROUP), sort=False):
        a = g["success_mujoco"].astype(bool).to_numpy()
        b = g["success_drake"].astype(bool).to_numpy()
        b_only, c_only = int(np.sum(a & ~b)), int(np.sum(~a & b))
        row = dict(zip(GROUP, key, strict=True))
        row.update(
            trials=len(g),
            seeds=int(g["seed"].nunique()),
            mujoco=int(a.sum()),
            drake=int(b.sum()),
            both=int(np.sum(a & b)),
            mujoco_only=b_only,
            drake_only=c_only,
            p=mcnemar(b_only, c_only),
            agree=float(np.mean(a == b)),
        )
        for sim in SIMULATORS:
            for col in ("entry_tilt_deg", "lateral_travel_mm", "max_rotation_deg"):
                row[f"{col}_{sim}"] = median_abs(g[f"{col}_{sim}"])
            row[f"mean_squeeze_N_{sim}"] = float(np.nanmean(g[f"mean_squeeze_N_{sim}"]))
        rows.append(row)
    return pd.DataFrame(rows)


def reasons(table: pd.DataFrame) -> pd.DataFrame:
    """Per group (:data:`GROUP`) and simulator, how many trials ended for each reason."""
    parts = []
    for sim in SIMULATORS:
        counts = (
            table.groupby([*GROUP, f"reason_{sim}"], sort=False)
            .size()
            .reset_index(name="trials")
            .rename(columns={f"reason_{sim}": "reason"})
        )
        parts.append(counts.assign(simulator=sim))
    return pd.concat(parts, ignore_index=True)[["simulator", *GROUP, "reason", "trials"]]


def base_deviance(agree: pd.DataFrame) -> dict[str, float]:
    """Each simulator's deviance of the Table I base rows (study ``table1``, method ``base``,
    pooled over seeds) against the paper's five base counts; NaN where a row is missing."""
    base = agree[(agree["study"] == "table1") & (agree["method"] == "base")]
    out = {}
    for sim in SIMULATORS:
        ks, ns = [], []
        for task, ratio in ROWS:
            r = base[(base["task"] == task) & np.isclose(base["chamfer_ratio"], ratio)]
            ks.append(int(r[sim].sum()))
            ns.append(int(r["trials"].sum()))
        out[sim] = deviance(ks, ns) if all(ns) else math.nan
    return out


def _paired(first: pd.DataFrame, second: pd.DataFrame, sim: str):
    """``(b, c)`` of two job groups' trials paired on (seed, trial): ``b`` where ``second``
    succeeds and ``first`` fails in simulator ``sim``, ``c`` the reverse."""
    col = f"success_{sim}"
    pairs = first[["seed", "trial", col]].merge(
        second[["seed", "trial", col]], on=["seed", "trial"], validate="1:1"
    )
    a, b = pairs[f"{col}_x"].astype(bool), pairs[f"{col}_y"].astype(bool)
    return int((b & ~a).sum()), int((a & ~b).sum())


def _row(name: str, test: str, values: dict, holds: dict) -> dict:
    return {
        "conclusion": name,
        "test": test,
        **{f"value_{s}": values[s] for s in SIMULATORS},
        **{f"holds_{s}": bool(holds[s]) for s in SIMULATORS},
    }


def _capture(deviances: dict[str, float]) -> list[dict]:
    return [
        _row(
            "capture law",
            "straight insertion on the calibration's poses: deviance against the paper's "
            "base counts <= 11.07",
            {s: f"deviance {deviances[s]:.2f}" for s in SIMULATORS},
            {s: deviances[s] <= CHI2_5DF_95 for s in SIMULATORS},
        )
    ]


def _table1(table: pd.DataFrame) -> list[dict]:
    """Robust against base and the tilt at entry, per Table I row."""
    t1 = table[table["study"] == "table1"]
    base_rows, robust_rows = t1[t1["method"] == "base"], t1[t1["method"] == "robust"]
    values, holds = {s: [] for s in SIMULATORS}, dict.fromkeys(SIMULATORS, True)
    tilts, tilt_holds = {s: [] for s in SIMULATORS}, dict.fromkeys(SIMULATORS, True)
    seen = False
    for task, ratio in ROWS:
        where = (base_rows["task"] == task) & np.isclose(base_rows["chamfer_ratio"], ratio)
        there = (robust_rows["task"] == task) & np.isclose(robust_rows["chamfer_ratio"], ratio)
        b_rows, r_rows = base_rows[where], robust_rows[there]
        if b_rows.empty or r_rows.empty:
            continue
        seen = True
        for sim in SIMULATORS:
            b, c = _paired(b_rows, r_rows, sim)
            values[sim].append(f"{task} {ratio:g} {b}:{c}")
            holds[sim] &= b > c and mcnemar(b, c) < ALPHA
            col, ok = f"entry_tilt_deg_{sim}", f"success_{sim}"
            med_b = median_abs(b_rows.loc[b_rows[ok].astype(bool), col])
            med_r = median_abs(r_rows.loc[r_rows[ok].astype(bool), col])
            tilts[sim].append(f"{task} {ratio:g} {med_r:.1f}° vs {med_b:.1f}°")
            tilt_holds[sim] &= bool(med_r > med_b)
    if not seen:
        return []
    return [
        _row(
            "robust beats base",
            "per Table I row, robust:base discordant trials b:c with b > c and McNemar p < 0.05",
            {s: "; ".join(values[s]) for s in SIMULATORS},
            holds,
        ),
        _row(
            "tilted entry",
            "per Table I row, median |tilt at entry| of robust successes > base successes'",
            {s: "; ".join(tilts[s]) for s in SIMULATORS},
            tilt_holds,
        ),
    ]


def _literal(table: pd.DataFrame) -> list[dict]:
    literal = table[table["method"] == f"robust{PAPER_COST}"]
    if literal.empty:
        return []
    vals, ok = {}, {}
    for sim in SIMULATORS:
        won = int(literal[f"success_{sim}"].astype(bool).sum())
        failed = literal[~literal[f"success_{sim}"].astype(bool)]
        short = int((failed[f"reason_{sim}"] == "misaligned").sum())
        vals[sim] = f"{won}/{len(literal)} inserted, {short}/{len(failed)} failures misaligned"
        ok[sim] = won <= 0.05 * len(literal) and short > 0.5 * len(failed)
    return [
        _row(
            "the literal cost stops short",
            "literal-cost robust policies insert on <= 5 % of trials, most failures misaligned",
            vals,
            ok,
        )
    ]


def _squeeze(friction: pd.DataFrame, low: float, high: float) -> dict:
    vals, ok = {s: [] for s in SIMULATORS}, dict.fromkeys(SIMULATORS, True)
    for world in sorted(friction["eval_mu"].unique()):
        here = friction[np.isclose(friction["eval_mu"], world)]
        for sim in SIMULATORS:
            col = f"mean_squeeze_N_{sim}"
            lo = float(np.nanmean(here.loc[np.isclose(here["mu"], low), col]))
            hi = float(np.nanmean(here.loc[np.isclose(here["mu"], high), col]))
            vals[sim].append(f"at μ {world:g}: {lo:.1f} N vs {hi:.1f} N")
            ok[sim] &= lo > hi
    return _row(
        f"friction: DMP_{low:g} squeezes harder",
        f"mean squeeze of the policy trained at μ {low:g} > at μ {high:g}, each world",
        {s: "; ".join(vals[s]) for s in SIMULATORS},
        ok,
    )


def _cross_test(friction: pd.DataFrame, low: float, high: float) -> dict:
    world = friction[np.isclose(friction["eval_mu"], low)]
    first, second = world[np.isclose(world["mu"], high)], world[np.isclose(world["mu"], low)]
    vals, ok = {}, {}
    for sim in SIMULATORS:
        b, c = _paired(first, second, sim)
        k_lo = int(second[f"success_{sim}"].astype(bool).sum())
        k_hi = int(first[f"success_{sim}"].astype(bool).sum())
        p = mcnemar(b, c)
        vals[sim] = f"DMP_{low:g} {k_lo}, DMP_{high:g} {k_hi} of {len(second)}, p = {p:.2g}"
        ok[sim] = b > c and p < ALPHA
    return _row(
        "friction cross-test",
        f"at μ {low:g}, DMP_{low:g} succeeds more than DMP_{high:g}, McNemar p < 0.05",
        vals,
        ok,
    )


def _friction(table: pd.DataFrame) -> list[dict]:
    friction = table[table["study"] == "friction"]
    if not (friction["mu"].nunique() == 2 and friction["eval_mu"].nunique() == 2):
        return []
    low, high = sorted(friction["mu"].unique())
    return [_squeeze(friction, low, high), _cross_test(friction, low, high)]


def conclusions(
    table: pd.DataFrame | None, deviances: dict[str, float] | None = None
) -> pd.DataFrame:
    """The project's conclusions, each tested the same way on MuJoCo's and on Drake's
    outcomes: one row per conclusion with its test, the measured value and whether it holds
    in each simulator (``holds_mujoco``, ``holds_drake``); a conclusion whose data are not in
    ``table`` (the replay) or ``deviances`` (the straight insertion's) is left out.

    - ``capture law``: the straight insertion on the calibration's poses is consistent with
      the paper's five base counts, deviance ≤ χ²₅(95 %) = 11.07.
    - ``robust beats base``: on every Table I row, robust succeeds more often than base on
      the same trials, exact McNemar p < 0.05 (seeds pooled).
    - ``tilted entry``: on every Table I row the robust successes meet the fixture more
      tilted than the base successes (median |tilt at entry|).
    - ``the literal cost stops short``: the literal-cost (paper Φ) robust policies insert on
      at most 5 % of their trials and most of their failures are ``misaligned``.
    - ``friction: DMP_low squeezes harder``: the policy trained at the lower pads' μ presses
      harder on average than the one trained at the higher, in each test world.
    - ``friction cross-test``: in the low-μ world the low-μ policy succeeds more often than
      the high-μ one on the same trials, McNemar p < 0.05.
    """
    rows = _capture(deviances) if deviances else []
    if table is not None and not table.empty:
        rows += _table1(table) + _literal(table) + _friction(table)
    return pd.DataFrame(rows)
