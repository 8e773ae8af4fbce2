"""``mcexp drake [SWEEP...] --out DIR [--grid N] [--tilts K] [--trials N] [--workers W]``.

The cross-simulator check: the project's capture law and its finished policies in Drake, the
paper's simulator (:mod:`mcexp.studies.drake`), beside MuJoCo on the same poses.  Every
conclusion the project draws rests on one contact model; this study says which of them a
second, independent one (hydroelastic contact, SAP) reproduces.

Three parts:

1. **capture** (``--grid N`` offsets, ``--tilts K`` tilts; 0 skips it): the straight
   insertion (the Θ = 0 DMP of :func:`mcexp.studies.probe.straight_dmp`) on every Table I row
   against the bore entrance's lateral offset ``δx`` over ±1.6 capture half-widths ``c +
   clearance/2`` and its tilt ``δθ`` over ±2 σθ, in both simulators.  Beside it the capture
   law: a straight insertion succeeds when the entrance lies within the chamfer, so under the
   camera's error (the entrance's sideways standard deviation σ, about 32 mm in the
   calibrated scene, :func:`~mcexp.core.uncertainty.entrance_lateral_std`) its rate is ``P =
   2Φ(c/σ) − 1``; each simulator's curve at ``δθ = 0`` gives its own ``P`` (the curve
   averaged over ``N(0, σ²)``) and its capture edges.
2. **straight** (``--trials N`` per row; 0 skips it): the straight insertion on the
   calibration's own pose trials (``conf/calibration.yaml``'s seed, never Table I's test
   trials) in both simulators, and each one's binomial deviance against the paper's five
   base counts (MuJoCo's is the calibration's own fit at ``--trials 100``).
3. **replay** (the SWEEP folders; none skips it): every finished set-point policy (DMP,
   straight, spiral) under them, its saved controls replayed in Drake on its own held-out
   trials and judged by its own criteria; MuJoCo's outcomes are those its ``trials.csv``
   recorded.  Per group of jobs (study, row, method, the pads' μ in training and test): the
   successes in each simulator, the trials where they disagree with the exact McNemar test,
   the failure reasons on each side, and the strategy columns (tilt at entry, lateral
   travel, largest rotation, mean squeeze).  PPO's closed-loop policies are not replayed.

Last, :func:`conclusions` tests each of the project's conclusions (the capture law, robust
against base, the literal cost's stopping short, the tilted entry, the friction study) the
same way on each simulator's outcomes.

Drake's rollouts are independent and run on ``--workers`` processes (joblib); each worker
builds a Drake scene per scene parameters once.  Writes ``capture.csv``,
``capture_law.csv``, ``straight.csv`` (per row) and ``straight_trials.csv``, ``replay.csv``,
``agreement.csv``, ``reasons.csv``, ``conclusions.csv``, ``drake.json`` (the deviances, the
versions, the timings) and the figures ``capture``, ``capture_law`` and ``agreement``.
"""

from __future__ import annotations

import argparse
import math
import os
import shlex
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from mcexp.analysis import plots
from mcexp.analysis.baselines import PAPER_COST, method_label
from mcexp.analysis.plots.drake import agreement_figure, capture_figure, capture_law_figure
from mcexp.analysis.predictions import CHI2_5DF_95, deviance
from mcexp.analysis.stats import ALPHA, mcnemar
from mcexp.core.paper import TABLE1
from mcexp.core.uncertainty import PoseUncertainty, entrance_lateral_std
from mcexp.experiment import checkpoint
from mcexp.experiment.config import criteria
from mcexp.experiment.evaluate import trial_rows
from mcexp.experiment.jobfolder import (
    check_out,
    find_jobs,
    read_config,
    read_metrics,
    read_trials,
    write_csv,
)
from mcexp.experiment.provenance import made_by, versions
from mcexp.sim.rollout import Simulator
from mcexp.sim.scene import build_scene
from mcexp.sim.success import SuccessCriteria
from mcexp.studies.calibration import calibration_poses, load_grid
from mcexp.studies.drake import DrakeMissing, DrakeScene, _pydrake, job_controls, physics_controls
from mcexp.studies.probe import ROWS, straight_dmp, straight_trials

__all__ = [
    "COMPARED",
    "GRID",
    "GROUP",
    "SPAN",
    "TILTS",
    "agreement",
    "capture",
    "capture_law",
    "capture_poses",
    "conclusions",
    "drake_trials",
    "law",
    "reasons",
    "replay",
    "straight",
    "straight_controls",
]

GRID = 33
"""Offsets per tilt of the capture grid (odd, so that ``δx = 0`` is on it)."""
TILTS = 3
"""Tilts of the capture grid: ``−2σθ, 0, 2σθ``."""
SPAN = 1.6
"""The capture grid's half width in capture half-widths ``c + clearance/2``: past the edge on
both sides, so that each curve shows where capture ends."""
COMPARED = (
    "success",
    "reason",
    "depth_mm",
    "entry_tilt_deg",
    "lateral_travel_mm",
    "max_rotation_deg",
    "mean_squeeze_N",
)
"""What a replay compares per trial (columns of ``trials.csv`` and of Drake's trial rows)."""
GROUP = ("study", "task", "chamfer_ratio", "method", "mu", "eval_mu")
"""The keys of a group of jobs in the agreement table (one group: a row's seeds)."""
SIMULATORS = ("mujoco", "drake")


# -------------------------------------------------------------------------------- the law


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


# ------------------------------------------------------------------------------ simulating


_SCENES: dict[str, DrakeScene] = {}
"""This process's Drake scenes, one per scene parameters (a worker builds each once)."""


def _drake_scene(params) -> DrakeScene:
    key = repr(params)
    if key not in _SCENES:
        _SCENES[key] = DrakeScene(params)
    return _SCENES[key]


def drake_trials(params, controls, poses, crit: SuccessCriteria | None = None) -> list[dict]:
    """Drake's trial rows (:func:`mcexp.experiment.evaluate.trial_rows`' columns but the
    cost, and ``diverged``, ``substeps``, ``solver_failed``: see
    :meth:`~mcexp.studies.drake.DrakeScene.rollout`) of set points ``controls (n, 4)`` on
    hole poses ``(B, 3)`` in the scene of ``params``, the pads' contact forces recorded (the
    squeeze)."""
    scene = _drake_scene(params)
    poses = np.asarray(poses, dtype=float).reshape(-1, 3)
    controls = np.asarray(controls, dtype=float)
    traj = scene.rollout(
        np.broadcast_to(controls, (len(poses), *controls.shape)), poses, forces=True
    )
    rows = trial_rows(traj, np.full(len(poses), np.nan), poses, scene.scene, crit)
    for i, row in enumerate(rows):
        del row["cost"]
        row["diverged"] = bool(traj.diverged[i])
        row["substeps"] = int(traj.substeps[i])
        row["solver_failed"] = bool(traj.solver_failed[i])
    return rows


def _run(tasks: list[tuple], workers: int, what: str) -> list[list[dict]]:
    """:func:`drake_trials` of every task, on ``workers`` processes, with a progress bar."""
    from joblib import Parallel, delayed
    from tqdm import tqdm

    if workers <= 1:
        return [drake_trials(*t) for t in tqdm(tasks, desc=what, leave=False)]
    results = Parallel(n_jobs=workers, return_as="generator")(
        delayed(drake_trials)(*t) for t in tasks
    )
    return list(tqdm(results, total=len(tasks), desc=what, leave=False))


def straight_controls(params) -> np.ndarray:
    """The straight insertion's set points at ``params``' physics rate: the DMP of
    :func:`~mcexp.studies.probe.straight_dmp` at Θ = 0 from the settled grasp's controls to a
    full insertion at the estimate, as :func:`~mcexp.studies.probe.straight_trials` applies
    it in MuJoCo."""
    scene = build_scene(params)
    dmp = straight_dmp()
    u0 = scene.grasp_controls(scene.start_pose())
    return physics_controls(dmp, np.zeros(dmp.shape), u0, scene.insertion_goal(), params.timestep)


def _row_params(task: str, ratio: float):
    return build_scene(task, chamfer_ratio=ratio).params


def _mujoco_straight(params, poses) -> list[dict]:
    with Simulator(build_scene(params)) as sim:
        return straight_trials(sim, np.asarray(poses, dtype=float))


# ----------------------------------------------------------------------------- the capture


def capture_poses(params, n: int = GRID, tilts: int = TILTS) -> np.ndarray:
    """The capture grid's entrance offsets ``(n · tilts, 3)``: ``δx`` over ±:data:`SPAN`
    capture half-widths (``c + clearance/2``), ``δy = 0``, ``δθ`` over ±2 σθ of the paper's
    camera (``0`` alone for one tilt); tilt outermost."""
    if n < 2 or tilts < 1:
        raise ValueError(f"the capture grid needs n >= 2 offsets and tilts >= 1, got {n}, {tilts}")
    half = params.chamfer + 0.5 * params.clearance
    dx = np.linspace(-SPAN * half, SPAN * half, n)
    s_th = PoseUncertainty().sigma[2]
    dth = np.linspace(-2 * s_th, 2 * s_th, tilts) if tilts > 1 else np.zeros(1)
    gth, gx = np.meshgrid(dth, dx, indexing="ij")
    return np.column_stack([gx.ravel(), np.zeros(gx.size), gth.ravel()])


def _rows_of(task, ratio, simulator, rows) -> list[dict]:
    return [
        {
            "simulator": simulator,
            "task": task,
            "chamfer_ratio": ratio,
            **{k: r[k] for k in ("dx_mm", "dtheta_deg", "success", "reason", "depth_mm")},
            **{k: r.get(k, math.nan) for k in ("substeps", "solver_failed")},
        }
        for r in rows
    ]


def capture(n: int = GRID, tilts: int = TILTS, workers: int = 1) -> pd.DataFrame:
    """The straight insertion on the capture grid of every Table I row, in MuJoCo and in
    Drake: one row per simulator and grid point (``simulator, task, chamfer_ratio, dx_mm,
    dtheta_deg, success, reason, depth_mm``, and Drake's ``substeps`` and
    ``solver_failed``)."""
    out, tasks, keys = [], [], []
    for task, ratio in ROWS:
        params = _row_params(task, ratio)
        poses = capture_poses(params, n, tilts)
        out += _rows_of(task, ratio, "mujoco", _mujoco_straight(params, poses))
        controls = straight_controls(params)
        for chunk in np.split(poses, tilts):
            tasks.append((params, controls, chunk))
            keys.append((task, ratio))
    for (task, ratio), rows in zip(keys, _run(tasks, workers, "capture"), strict=True):
        out += _rows_of(task, ratio, "drake", rows)
    return pd.DataFrame(out)


def capture_law(grid: pd.DataFrame) -> pd.DataFrame:
    """Per Table I row and simulator: the chamfer ``c``, the entrance's sideways σ, the law's
    ``P = 2Φ(c/σ) − 1``, the rate the simulator's curve at ``δθ = 0`` gives under ``N(0,
    σ²)`` and that curve's capture edges (mm), with the geometric half-width ``c +
    clearance/2`` they are to be read against."""
    rows = []
    for (sim, task, ratio), g in grid.groupby(["simulator", "task", "chamfer_ratio"], sort=False):
        params = _row_params(task, ratio)
        sigma = entrance_lateral_std(PoseUncertainty(), params)
        flat = g[np.isclose(g["dtheta_deg"], 0.0)]
        lo, hi = (
            capture_edges(flat["dx_mm"], flat["success"]) if len(flat) else (math.nan, math.nan)
        )
        rows.append(
            {
                "simulator": sim,
                "task": task,
                "chamfer_ratio": ratio,
                "chamfer_mm": params.chamfer * 1e3,
                "half_width_mm": (params.chamfer + 0.5 * params.clearance) * 1e3,
                "sigma_mm": sigma * 1e3,
                "law": law(params.chamfer, sigma),
                "curve_rate": (
                    curve_rate(flat["dx_mm"] / 1e3, flat["success"], sigma)
                    if len(flat) > 1
                    else math.nan
                ),
                "edge_lo_mm": lo,
                "edge_hi_mm": hi,
                "grid_successes": int(g["success"].sum()),
                "grid_points": len(g),
            }
        )
    return pd.DataFrame(rows)


# ---------------------------------------------------------------------------- the straight


def straight(trials: int, workers: int = 1) -> tuple[pd.DataFrame, pd.DataFrame, dict]:
    """The straight insertion on the calibration's pose trials of every Table I row
    (``trials`` per row), in both simulators on the same poses: ``(per trial, per row,
    deviance)``.  Per trial: ``simulator, task, chamfer_ratio, trial, dx_mm, dy_mm,
    dtheta_deg, success, reason`` (and Drake's ``substeps``, ``solver_failed``).  Per row:
    each simulator's successes, the trials where one alone succeeds with the exact McNemar
    p, the paper's base count and the law's expected count.  The deviance: each simulator's
    against the paper's five base counts."""
    grid = load_grid()
    keep = ("trial", "dx_mm", "dy_mm", "dtheta_deg", "success", "reason")
    drake_only = ("substeps", "solver_failed")
    per_trial, tasks, spans = [], [], []
    for i, (task, ratio) in enumerate(ROWS):
        params = _row_params(task, ratio)
        poses = calibration_poses(grid, i, params, trials)
        for r in _mujoco_straight(params, poses):
            per_trial.append(
                {
                    "simulator": "mujoco",
                    "task": task,
                    "chamfer_ratio": ratio,
                    **{k: r[k] for k in keep},
                }
            )
        controls = straight_controls(params)
        start = len(tasks)
        for chunk in np.array_split(poses, max(1, math.ceil(len(poses) / 20))):
            tasks.append((params, controls, chunk))
        spans.append((task, ratio, start, len(tasks)))
    done = _run(tasks, workers, "straight")
    for task, ratio, a, b in spans:
        rows = [r for chunk in done[a:b] for r in chunk]
        for k, r in enumerate(rows):
            per_trial.append(
                {
                    "simulator": "drake",
                    "task": task,
                    "chamfer_ratio": ratio,
                    **{c: r[c] for c in (*keep, *drake_only)},
                    "trial": k,
                }
            )
    per_trial = pd.DataFrame(per_trial)
    summary = []
    for task, ratio in ROWS:
        here = per_trial[(per_trial["task"] == task) & (per_trial["chamfer_ratio"] == ratio)]
        ok = {
            sim: here[here["simulator"] == sim].sort_values("trial")["success"].to_numpy(bool)
            for sim in SIMULATORS
        }
        params = _row_params(task, ratio)
        sigma = entrance_lateral_std(PoseUncertainty(), params)
        only_m = int(np.sum(ok["mujoco"] & ~ok["drake"]))
        only_d = int(np.sum(~ok["mujoco"] & ok["drake"]))
        summary.append(
            {
                "task": task,
                "chamfer_ratio": ratio,
                "trials": trials,
                "mujoco": int(ok["mujoco"].sum()),
                "drake": int(ok["drake"].sum()),
                "mujoco_only": only_m,
                "drake_only": only_d,
                "p": mcnemar(only_m, only_d),
                "paper_base": TABLE1[(task, ratio)][0],
                "chamfer_mm": params.chamfer * 1e3,
                "sigma_mm": sigma * 1e3,
                "law_expected": trials * law(params.chamfer, sigma),
            }
        )
    summary = pd.DataFrame(summary)
    dev = {sim: deviance(summary[sim].tolist(), trials) for sim in SIMULATORS}
    return per_trial, summary, dev


# ------------------------------------------------------------------------------ the replay


def _job_keys(job: Path) -> dict | None:
    """The group keys of a job (:data:`GROUP`, ``seed``), or None for a closed-loop policy."""
    m, cfg = read_metrics(job), read_config(job)
    if m.identity.method == "ppo":
        return None
    return {
        "job": f"{job.parent.name}/{job.name}",
        "study": m.identity.study,
        "task": m.identity.task,
        "chamfer_ratio": float(m.setting.chamfer_ratio),
        "method": method_label(m.identity.method, m.identity.optimizer, cfg),
        "mu": float(m.setting.mu),
        "eval_mu": float(m.setting.eval_mu),
        "seed": int(m.identity.seed),
    }


def replay(paths, workers: int = 1) -> tuple[pd.DataFrame, list[str]]:
    """Every finished set-point job under ``paths`` in Drake on its held-out trials: one row
    per trial with the job's keys, the trial's offset and :data:`COMPARED` per simulator
    (``<column>_mujoco`` from ``trials.csv``, ``<column>_drake``); and notes (jobs left
    out)."""
    tasks, metas, notes = [], [], []
    for job in find_jobs(paths):
        keys = _job_keys(job)
        if keys is None:
            notes.append(f"{job}: a closed-loop policy (ppo): not replayed")
            continue
        params, controls, poses = job_controls(job)
        tasks.append((params, controls, poses, criteria(read_config(job))))
        metas.append((keys, read_trials(job)))
    rows = []
    for (keys, trials), drake in zip(metas, _run(tasks, workers, "replay"), strict=True):
        for t, d in zip(trials.to_dict("records"), drake, strict=True):
            row = {**keys, "trial": int(t["trial"])}
            row.update({k: t[k] for k in ("dx_mm", "dy_mm", "dtheta_deg")})
            for col in COMPARED:
                row[f"{col}_mujoco"] = t.get(col, math.nan)
                row[f"{col}_drake"] = d[col]
            for col in ("diverged", "substeps", "solver_failed"):
                row[f"{col}_drake"] = d[col]
            rows.append(row)
    return pd.DataFrame(rows), notes


def _median_abs(values) -> float:
    v = np.abs(np.asarray(values, dtype=float))
    v = v[np.isfinite(v)]
    return float(np.median(v)) if v.size else math.nan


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
                row[f"{col}_{sim}"] = _median_abs(g[f"{col}_{sim}"])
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


# ------------------------------------------------------------------------- the conclusions


def _paired(first: pd.DataFrame, second: pd.DataFrame, sim: str):
    """``(b, c)`` of two job groups' trials paired on (seed, trial): ``b`` where ``second``
    succeeds and ``first`` fails in simulator ``sim``, ``c`` the reverse."""
    col = f"success_{sim}"
    pairs = first[["seed", "trial", col]].merge(
        second[["seed", "trial", col]], on=["seed", "trial"], validate="1:1"
    )
    a, b = pairs[f"{col}_x"].astype(bool), pairs[f"{col}_y"].astype(bool)
    return int((b & ~a).sum()), int((a & ~b).sum())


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
    - ``the literal cost stops short``: the literal-cost (paper Φ) robust policies insert on
      at most 5 % of their trials and most of their failures are ``misaligned``.
    - ``tilted entry``: on every Table I row the robust successes meet the fixture more
      tilted than the base successes (median |tilt at entry|).
    - ``friction: DMP_low squeezes harder``: the policy trained at the lower pads' μ presses
      harder on average than the one trained at the higher, in each test world.
    - ``friction cross-test``: in the low-μ world the low-μ policy succeeds more often than
      the high-μ one on the same trials, McNemar p < 0.05.
    """
    rows = []

    def add(name, test, values: dict, holds: dict):
        rows.append(
            {
                "conclusion": name,
                "test": test,
                **{f"value_{s}": values[s] for s in SIMULATORS},
                **{f"holds_{s}": bool(holds[s]) for s in SIMULATORS},
            }
        )

    if deviances:
        add(
            "capture law",
            "straight insertion on the calibration's poses: deviance against the paper's "
            "base counts <= 11.07",
            {s: f"deviance {deviances[s]:.2f}" for s in SIMULATORS},
            {s: deviances[s] <= CHI2_5DF_95 for s in SIMULATORS},
        )
    if table is None or table.empty:
        return pd.DataFrame(rows)
    t1 = table[table["study"] == "table1"]
    base_rows = t1[t1["method"] == "base"]
    robust_rows = t1[t1["method"] == "robust"]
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
            p = mcnemar(b, c)
            values[sim].append(f"{task} {ratio:g} {b}:{c}")
            holds[sim] &= b > c and p < ALPHA
            col, ok = f"entry_tilt_deg_{sim}", f"success_{sim}"
            med_b = _median_abs(b_rows.loc[b_rows[ok].astype(bool), col])
            med_r = _median_abs(r_rows.loc[r_rows[ok].astype(bool), col])
            tilts[sim].append(f"{task} {ratio:g} {med_r:.1f}° vs {med_b:.1f}°")
            tilt_holds[sim] &= bool(med_r > med_b)
    if seen:
        add(
            "robust beats base",
            "per Table I row, robust:base discordant trials b:c with b > c and McNemar p < 0.05",
            {s: "; ".join(values[s]) for s in SIMULATORS},
            holds,
        )
        add(
            "tilted entry",
            "per Table I row, median |tilt at entry| of robust successes > base successes'",
            {s: "; ".join(tilts[s]) for s in SIMULATORS},
            tilt_holds,
        )
    literal = table[table["method"] == f"robust{PAPER_COST}"]
    if len(literal):
        vals, ok = {}, {}
        for sim in SIMULATORS:
            won = int(literal[f"success_{sim}"].astype(bool).sum())
            failed = literal[~literal[f"success_{sim}"].astype(bool)]
            short = int((failed[f"reason_{sim}"] == "misaligned").sum())
            vals[sim] = f"{won}/{len(literal)} inserted, {short}/{len(failed)} failures misaligned"
            ok[sim] = won <= 0.05 * len(literal) and short > 0.5 * len(failed)
        add(
            "the literal cost stops short",
            "literal-cost robust policies insert on <= 5 % of trials, most failures misaligned",
            vals,
            ok,
        )
    friction = table[table["study"] == "friction"]
    if friction["mu"].nunique() == 2 and friction["eval_mu"].nunique() == 2:
        low, high = sorted(friction["mu"].unique())
        squeeze_vals, squeeze_ok = {s: [] for s in SIMULATORS}, dict.fromkeys(SIMULATORS, True)
        for world in sorted(friction["eval_mu"].unique()):
            here = friction[np.isclose(friction["eval_mu"], world)]
            for sim in SIMULATORS:
                col = f"mean_squeeze_N_{sim}"
                lo = float(np.nanmean(here.loc[np.isclose(here["mu"], low), col]))
                hi = float(np.nanmean(here.loc[np.isclose(here["mu"], high), col]))
                squeeze_vals[sim].append(f"at μ {world:g}: {lo:.1f} N vs {hi:.1f} N")
                squeeze_ok[sim] &= lo > hi
        add(
            f"friction: DMP_{low:g} squeezes harder",
            f"mean squeeze of the policy trained at μ {low:g} > at μ {high:g}, each world",
            {s: "; ".join(squeeze_vals[s]) for s in SIMULATORS},
            squeeze_ok,
        )
        world = friction[np.isclose(friction["eval_mu"], low)]
        first = world[np.isclose(world["mu"], high)]
        second = world[np.isclose(world["mu"], low)]
        vals, ok = {}, {}
        for sim in SIMULATORS:
            b, c = _paired(first, second, sim)
            k_lo = int(second[f"success_{sim}"].astype(bool).sum())
            k_hi = int(first[f"success_{sim}"].astype(bool).sum())
            p = mcnemar(b, c)
            vals[sim] = f"DMP_{low:g} {k_lo}, DMP_{high:g} {k_hi} of {len(second)}, p = {p:.2g}"
            ok[sim] = b > c and p < ALPHA
        add(
            "friction cross-test",
            f"at μ {low:g}, DMP_{low:g} succeeds more than DMP_{high:g}, McNemar p < 0.05",
            vals,
            ok,
        )
    return pd.DataFrame(rows)


# ------------------------------------------------------------------------------ the command


def read(folder: str | Path) -> dict:
    """The study's tables as written (absent parts as empty tables) and ``drake.json``."""
    folder = Path(folder)
    names = (
        "capture",
        "capture_law",
        "straight",
        "straight_trials",
        "replay",
        "agreement",
        "reasons",
        "conclusions",
    )
    out = {}
    for name in names:
        path = folder / f"{name}.csv"
        out[name] = pd.read_csv(path) if path.exists() else pd.DataFrame()
    out["summary"] = checkpoint.load_json(folder / "drake.json")
    return out


def main(argv: list[str] | None = None) -> None:
    prog = "mcexp drake"
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n")[0])
    parser.add_argument("paths", nargs="*", help="sweep folders whose jobs to replay")
    parser.add_argument("--out", required=True, help="folder for the tables and figures")
    parser.add_argument("--grid", type=int, default=GRID, help="capture offsets per tilt (0: none)")
    parser.add_argument("--tilts", type=int, default=TILTS, help="capture tilts (odd)")
    parser.add_argument(
        "--trials", type=int, default=None, help="calibration poses per row (0: none)"
    )
    parser.add_argument(
        "--workers", type=int, default=os.cpu_count() or 1, help="processes for Drake"
    )
    args = parser.parse_args(argv)
    check_out(prog, args.out)

    def refuse(what: str) -> None:
        print(f"{prog}: error: {what}", file=sys.stderr)
        sys.exit(2)

    try:
        _pydrake()
    except DrakeMissing as err:
        refuse(str(err))
    missing = [p for p in args.paths if not Path(p).is_dir()]
    if missing:
        refuse(f"no such folder: {missing[0]}")
    if args.grid == 1 or args.grid < 0 or (args.grid and args.tilts < 1):
        refuse(f"--grid {args.grid} --tilts {args.tilts}: a grid needs >= 2 offsets, >= 1 tilt")
    trials = load_grid().trials if args.trials is None else args.trials
    if trials < 0 or args.workers < 1:
        refuse(f"--trials {trials} --workers {args.workers}: trials >= 0, workers >= 1")
    out = Path(args.out)
    summary: dict = {"wall_s": {}, "workers": args.workers}
    started = time.perf_counter()
    grid = law_table = None
    if args.grid:
        t0 = time.perf_counter()
        grid = capture(args.grid, args.tilts, args.workers)
        law_table = capture_law(grid)
        summary["wall_s"]["capture"] = time.perf_counter() - t0
        write_csv(out / "capture.csv", grid)
        write_csv(out / "capture_law.csv", law_table)
        print(law_table.round(3).to_string(index=False))
    straight_table = None
    if trials:
        t0 = time.perf_counter()
        per_trial, straight_table, dev = straight(trials, args.workers)
        summary["wall_s"]["straight"] = time.perf_counter() - t0
        summary["straight_deviance"] = dev
        write_csv(out / "straight_trials.csv", per_trial)
        write_csv(out / "straight.csv", straight_table)
        print(straight_table.to_string(index=False))
        print("straight insertion's deviance: " + ", ".join(f"{s} {d:.2f}" for s, d in dev.items()))
    agree = None
    if args.paths:
        t0 = time.perf_counter()
        table, notes = replay(args.paths, args.workers)
        for note in notes:
            print(note)
        if table.empty:
            refuse(f"no set-point job to replay under {', '.join(args.paths)}")
        agree = agreement(table)
        summary["wall_s"]["replay"] = time.perf_counter() - t0
        summary["replayed_trials"] = len(table)
        summary["base_deviance"] = base_deviance(agree)
        write_csv(out / "replay.csv", table)
        write_csv(out / "agreement.csv", agree)
        write_csv(out / "reasons.csv", reasons(table))
        cols = [*GROUP, "trials", "mujoco", "drake", "mujoco_only", "drake_only", "p"]
        print(agree[cols].round(4).to_string(index=False))
    verdicts = conclusions(table if args.paths else None, summary.get("straight_deviance"))
    if len(verdicts):
        write_csv(out / "conclusions.csv", verdicts)
        print(verdicts[["conclusion", "holds_mujoco", "holds_drake"]].to_string(index=False))
    summary["wall_s"]["total"] = time.perf_counter() - started
    summary["versions"] = versions(["drake", "mujoco"])
    summary["made_by"] = made_by(shlex.join(["mcexp", "drake", *argv]))
    checkpoint.save_json(out / "drake.json", summary)
    with plots.stamping(summary["made_by"]):
        if grid is not None:
            plots.save(capture_figure(grid, law_table), out / "figures" / "capture")
        if law_table is not None or straight_table is not None:
            plots.save(
                capture_law_figure(law_table, straight_table), out / "figures" / "capture_law"
            )
        if agree is not None:
            plots.save(agreement_figure(agree), out / "figures" / "agreement")
    print(f"{prog}: {summary['wall_s']['total']:.0f} s on {args.workers} workers into {out}")


if __name__ == "__main__":
    main()
