"""``mcexp validation SWEEP... --out DIR``: learning curves as success on fixed validation
poses against the physics steps simulated, for every method that trains.

A learning curve in cost (``curve.csv``) cannot be laid beside a reinforcement-learning
policy's reward; success on the same poses can.  Every training seed has its fixed
validation poses (:func:`mcexp.experiment.evaluate.validation_poses`, drawn from their own
entropy: never the held-out test trials, never a training scenario), and every method
trained with that seed is measured on them:

- a DMP job (PI-BB or CMA-ES) keeps the policy after every update (``policy.npz``'s
  ``incumbents``); they are replayed here, with the policy the training started from
  (``policy.npz``'s ``start``; Θ = 0, the straight insertion, where it has none) as
  update 0, all of a job's in one batched rollout on the validation poses in the job's
  test world, and judged by :func:`mcexp.sim.success.judge`.  The
  physics steps after update ``k`` are the rollouts its first ``k`` updates simulated
  (``curve.csv``'s ``simulated``) times the physics steps of one rollout
  (:func:`mcexp.analysis.baselines.steps_per_rollout`); the replay's own rollouts are a
  measurement and are not counted;
- a reinforcement-learning job (``method.name == "ppo"``) measured its curve while it
  trained: its ``curve.csv``'s ``physics_steps`` and ``validation_success`` are read as
  they are.

Training-free methods (``straight``, ``spiral``) have no curve and are left out.  Writes
``validation.csv`` (one row per job and update) and the figure ``validation.png``/``.svg``
(:func:`mcexp.analysis.plots.baselines.validation_curves`).
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from mcexp.analysis import plots
from mcexp.analysis.baselines import PAPER_COST, method_label, steps_per_rollout
from mcexp.analysis.plots.baselines import validation_curves
from mcexp.analysis.refusal import refuse, refuse_missing
from mcexp.experiment.config import criteria, pose_uncertainty
from mcexp.experiment.evaluate import validation_poses
from mcexp.experiment.jobfolder import (
    check_out,
    find_jobs,
    read_config,
    read_curve,
    read_metrics,
    read_policy,
    write_csv,
)
from mcexp.experiment.objective import Objective
from mcexp.experiment.provenance import made_by
from mcexp.experiment.replay import load_job
from mcexp.sim.rollout import Simulator
from mcexp.sim.success import judge

__all__ = [
    "OPTIMIZER_NAMES",
    "TRAINING_FREE",
    "dmp_curve",
    "incumbent_success",
    "main",
    "rl_curve",
    "study",
]

TRAINING_FREE = ("straight", "spiral")
"""Methods without a training, hence without a learning curve."""
OPTIMIZER_NAMES = {"pibb": "PI-BB", "cmaes": "CMA-ES"}


def _identity(job: Path, cfg=None) -> dict:
    """The columns that say which job a curve is: its folder, row, method, curve label and
    seed (``cfg``: its config, read here where not given)."""
    m, cfg = read_metrics(job), read_config(job) if cfg is None else cfg
    label = method_label(m.identity.method, m.identity.optimizer, cfg)
    optimizer = OPTIMIZER_NAMES.get(m.identity.optimizer or "", m.identity.optimizer)
    is_rl = m.identity.method == "ppo"
    paper = PAPER_COST if label.endswith(PAPER_COST) else ""  # trained under the literal Φ
    return {
        "job": f"{job.parent.name}/{job.name}",
        "task": m.identity.task,
        "chamfer_ratio": m.setting.chamfer_ratio,
        "method": label,
        "curve": label if is_rl else f"{m.identity.method}, {optimizer}{paper}",
        "seed": int(m.identity.seed),
    }


def incumbent_success(job: str | Path, threads: int | None = None) -> np.ndarray:
    """``(updates + 1, trials)``: whether each update's incumbent (row 0: the start, Θ = 0
    where policy.npz keeps none) succeeds on each validation pose of the job's seed, in the
    job's test world; all of them in one batched rollout, judged by
    :func:`~mcexp.sim.success.judge`."""
    return _replay(Path(job), threads)[1]


def _replay(job: Path, threads: int | None):
    """``(cfg, success)``: the job's config and :func:`incumbent_success`'s table."""
    cfg, scene, dmp, _, u0, goal = load_job(job)
    policy = read_policy(job)
    incumbents = policy.incumbents
    if incumbents is None:
        raise ValueError(f"{job}: no incumbents in policy.npz (made before jobs kept them)")
    poses = validation_poses(int(cfg.seed), pose_uncertainty(cfg), scene.params)
    start = np.zeros((1, dmp.n_weights)) if policy.start is None else policy.start[None]
    thetas = np.concatenate([start, incumbents]).reshape(-1, *dmp.shape)
    with Simulator(scene, nthread=threads) as sim:
        if not np.allclose(sim.u0.ravel(), u0, atol=1e-12):
            raise ValueError(f"{job}: the settled start differs from the recorded one")
        traj = Objective(sim, dmp, poses, goal).simulate(thetas)
    ok = judge(traj, scene.params, criteria(cfg)).success
    return cfg, ok.reshape(len(thetas), len(poses))


def dmp_curve(job: str | Path, threads: int | None = None) -> pd.DataFrame:
    """A DMP job's validation curve: per update ``k`` (0: the start) the rollouts and physics
    steps its training had simulated and the successes of its incumbent on the validation
    poses of its seed (:func:`incumbent_success`)."""
    job = Path(job)
    cfg, ok = _replay(job, threads)
    curve = read_curve(job)
    if ok.shape[0] != len(curve) + 1:
        raise ValueError(f"{job}: {ok.shape[0] - 1} incumbents for {len(curve)} updates")
    steps = steps_per_rollout(cfg.policy.duration, cfg.policy.dt, cfg.physics.timestep)
    rollouts = np.r_[0, np.cumsum(curve["simulated"].to_numpy(dtype=int))]
    return pd.DataFrame(
        {
            **_identity(job, cfg),
            "update": np.arange(len(ok)),
            "rollouts": rollouts,
            "physics_steps": rollouts * steps,
            "successes": ok.sum(axis=1),
            "trials": ok.shape[1],
            "validation_success": ok.mean(axis=1),
        }
    )


def rl_curve(job: str | Path) -> pd.DataFrame:
    """A reinforcement-learning job's validation curve, as it recorded it (``curve.csv``'s
    ``physics_steps`` and ``validation_success`` per iteration)."""
    job = Path(job)
    curve = read_curve(job)
    lacking = [c for c in ("physics_steps", "validation_success") if c not in curve]
    if lacking:
        raise ValueError(f"{job}: curve.csv has no column {lacking[0]} (not a ppo job's curve?)")
    return pd.DataFrame(
        {
            **_identity(job),
            "update": np.arange(1, len(curve) + 1),
            "rollouts": curve["episodes"] if "episodes" in curve else np.nan,
            "physics_steps": curve["physics_steps"],
            "successes": np.nan,
            "trials": np.nan,
            "validation_success": curve["validation_success"],
        }
    )


def study(paths, methods=None, threads: int | None = None) -> tuple[pd.DataFrame, list[str]]:
    """``(curves, notes)``: the validation curve of every job under ``paths`` (of the methods
    named in ``methods``, all by default), and a note per job left out."""
    curves, notes = [], []
    for job in find_jobs(paths):
        method = read_metrics(job).identity.method
        if methods and method not in methods:
            continue
        if method in TRAINING_FREE:
            notes.append(f"{job.parent.name}/{job.name}: {method} does not train: no curve")
            continue
        curves.append(rl_curve(job) if method == "ppo" else dmp_curve(job, threads))
    return (pd.concat(curves, ignore_index=True) if curves else pd.DataFrame()), notes


def main(argv: list[str] | None = None) -> None:
    prog = "mcexp validation"
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = argparse.ArgumentParser(prog=prog, description=__doc__.split("\n")[0])
    parser.add_argument("paths", nargs="+", help="sweep folders of finished jobs")
    parser.add_argument(
        "--method",
        action="append",
        default=None,
        help="only jobs of this method.name (repeatable; default: every method that trains)",
    )
    parser.add_argument("--out", default=None, help="write validation.csv and the figure")
    args = parser.parse_args(argv)
    check_out(prog, args.out)
    refuse_missing(prog, args.paths)
    started = time.perf_counter()
    try:
        curves, notes = study(args.paths, args.method)
    except ValueError as err:
        refuse(prog, str(err))
    if curves.empty:
        refuse(prog, f"no job with a learning curve under {args.paths}")
    for note in notes:
        print(note)
    last = curves.groupby("job", sort=False).tail(1)
    summary = last.groupby(["task", "chamfer_ratio", "curve"], sort=False).agg(
        jobs=("job", "size"),
        final_validation_success=("validation_success", "mean"),
        physics_steps=("physics_steps", "mean"),
    )
    print(summary.reset_index().to_string(index=False, float_format=lambda v: f"{v:.3g}"))
    print(f"{curves['job'].nunique()} jobs in {time.perf_counter() - started:.1f} s")
    if args.out:
        out = Path(args.out)
        write_csv(out / "validation.csv", curves)
        with plots.stamping(made_by(shlex.join(["mcexp", "validation", *argv]))):
            plots.save(validation_curves(curves), out / "validation")


if __name__ == "__main__":
    main()
