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
from mcexp.analysis.baselines import method_label
from mcexp.analysis.plots.drake import agreement_figure, capture_figure, capture_law_figure
from mcexp.analysis.predictions import deviance
from mcexp.analysis.refusal import refuse, refuse_missing
from mcexp.analysis.stats import mcnemar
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
from mcexp.studies.crossverdicts import (
    GROUP,
    SIMULATORS,
    agreement,
    base_deviance,
    capture_edges,
    conclusions,
    curve_rate,
    law,
    reasons,
)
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
PROG = "mcexp drake"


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
    summary = pd.DataFrame([_straight_row(per_trial, task, ratio, trials) for task, ratio in ROWS])
    dev = {sim: deviance(summary[sim].tolist(), trials) for sim in SIMULATORS}
    return per_trial, summary, dev


def _straight_row(per_trial: pd.DataFrame, task: str, ratio: float, trials: int) -> dict:
    """One Table I row of :func:`straight`'s summary, from its per-trial table."""
    here = per_trial[(per_trial["task"] == task) & (per_trial["chamfer_ratio"] == ratio)]
    ok = {
        sim: here[here["simulator"] == sim].sort_values("trial")["success"].to_numpy(bool)
        for sim in SIMULATORS
    }
    params = _row_params(task, ratio)
    sigma = entrance_lateral_std(PoseUncertainty(), params)
    only_m = int(np.sum(ok["mujoco"] & ~ok["drake"]))
    only_d = int(np.sum(~ok["mujoco"] & ok["drake"]))
    return {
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


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n")[0])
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
    return parser


def _checked(args: argparse.Namespace) -> int:
    """The calibration poses per row, once the arguments and the extra are checked (a
    refusal exits with status 2 and one line)."""
    try:
        _pydrake()
    except DrakeMissing as err:
        refuse(PROG, str(err))
    refuse_missing(PROG, args.paths)
    if args.grid == 1 or args.grid < 0 or (args.grid and args.tilts < 1):
        refuse(
            PROG, f"--grid {args.grid} --tilts {args.tilts}: a grid needs >= 2 offsets, >= 1 tilt"
        )
    trials = load_grid().trials if args.trials is None else args.trials
    if trials < 0 or args.workers < 1:
        refuse(PROG, f"--trials {trials} --workers {args.workers}: trials >= 0, workers >= 1")
    return trials


def _capture_part(args, out: Path, summary: dict):
    t0 = time.perf_counter()
    grid = capture(args.grid, args.tilts, args.workers)
    law_table = capture_law(grid)
    summary["wall_s"]["capture"] = time.perf_counter() - t0
    write_csv(out / "capture.csv", grid)
    write_csv(out / "capture_law.csv", law_table)
    print(law_table.round(3).to_string(index=False))
    return grid, law_table


def _straight_part(trials: int, workers: int, out: Path, summary: dict) -> pd.DataFrame:
    t0 = time.perf_counter()
    per_trial, table, dev = straight(trials, workers)
    summary["wall_s"]["straight"] = time.perf_counter() - t0
    summary["straight_deviance"] = dev
    write_csv(out / "straight_trials.csv", per_trial)
    write_csv(out / "straight.csv", table)
    print(table.to_string(index=False))
    print("straight insertion's deviance: " + ", ".join(f"{s} {d:.2f}" for s, d in dev.items()))
    return table


def _replay_part(paths, workers: int, out: Path, summary: dict):
    t0 = time.perf_counter()
    table, notes = replay(paths, workers)
    for note in notes:
        print(note)
    if table.empty:
        refuse(PROG, f"no set-point job to replay under {', '.join(paths)}")
    agree = agreement(table)
    summary["wall_s"]["replay"] = time.perf_counter() - t0
    summary["replayed_trials"] = len(table)
    summary["base_deviance"] = base_deviance(agree)
    write_csv(out / "replay.csv", table)
    write_csv(out / "agreement.csv", agree)
    write_csv(out / "reasons.csv", reasons(table))
    cols = [*GROUP, "trials", "mujoco", "drake", "mujoco_only", "drake_only", "p"]
    print(agree[cols].round(4).to_string(index=False))
    return table, agree


def _figures(out: Path, made: str, grid, law_table, straight_table, agree) -> None:
    with plots.stamping(made):
        if grid is not None:
            plots.save(capture_figure(grid, law_table), out / "figures" / "capture")
        if law_table is not None or straight_table is not None:
            plots.save(
                capture_law_figure(law_table, straight_table), out / "figures" / "capture_law"
            )
        if agree is not None:
            plots.save(agreement_figure(agree), out / "figures" / "agreement")


def main(argv: list[str] | None = None) -> None:
    argv = sys.argv[1:] if argv is None else list(argv)
    args = _parser().parse_args(argv)
    check_out(PROG, args.out)
    trials = _checked(args)
    out = Path(args.out)
    summary: dict = {"wall_s": {}, "workers": args.workers}
    started = time.perf_counter()
    grid = law_table = straight_table = table = agree = None
    if args.grid:
        grid, law_table = _capture_part(args, out, summary)
    if trials:
        straight_table = _straight_part(trials, args.workers, out, summary)
    if args.paths:
        table, agree = _replay_part(args.paths, args.workers, out, summary)
    verdicts = conclusions(table, summary.get("straight_deviance"))
    if len(verdicts):
        write_csv(out / "conclusions.csv", verdicts)
        print(verdicts[["conclusion", "holds_mujoco", "holds_drake"]].to_string(index=False))
    summary["wall_s"]["total"] = time.perf_counter() - started
    summary["versions"] = versions(["drake", "mujoco"])
    summary["made_by"] = made_by(shlex.join(["mcexp", "drake", *argv]))
    checkpoint.save_json(out / "drake.json", summary)
    _figures(out, summary["made_by"], grid, law_table, straight_table, agree)
    print(f"{PROG}: {summary['wall_s']['total']:.0f} s on {args.workers} workers into {out}")


if __name__ == "__main__":
    main()
