"""``mcexp transfer SWEEP_DIR... [--out DIR] [--gaps] [--set KEY=VALUE ...]``.

Tests finished policies in the proxy world (:mod:`mcexp.core.world`), the stand-in for the paper's
hardware: every job folder's policy runs on its own paired test trials (the hole poses of
``(eval.seed, seed)``, moved by the run's camera bias) with each trial's physics drawn from the
proxy's ranges (``conf/world/proxy.yaml``, or the job's own ``world`` when it was trained with
one, e.g. ``robust_dr``).  No training: the policy, its start and its goal come from the job.
Policies trained with one seed face the same proxy trials whatever their method, so base,
robust and robust_dr are paired in the proxy as in simulation.

With ``--gaps`` every policy is also tested with each range alone at its extremes (the
one-at-a-time sensitivity): which gap hurts which policy.

Writes into ``--out`` (default ``results/transfer``):

- ``trials_proxy.csv``: one row per job and trial (the job's keys, then the trial as in a
  job's ``trials.csv``, with the trial's drawn physics);
- ``gaps.csv`` (``--gaps``): one row per job, range and level: ``key``, ``level`` (low or
  high), ``value`` (the signed offset: a fraction for relative ranges, m, s, degrees), the
  successes and the trials, and the job's successes in ``sim`` on the same trials;
- ``frames/<sweep>__<job>.npz``: each job's proxy trials at 25 frames a second (as a job's
  ``frames.npz``), so the book's sim/proxy video is rendered without simulating;
- ``transfer.json``: the ranges used, the jobs, the wall time, and how many robust_dr jobs'
  own proxy trials this reproduced.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import OmegaConf

from mcexp.analysis.refusal import refuse, refuse_missing
from mcexp.core.world import WorldRanges, apply_bias, extremes, physics_at
from mcexp.experiment import checkpoint
from mcexp.experiment.config import (
    ConfigError,
    WorldConfig,
    cost_params,
    criteria,
    pose_uncertainty,
    world_ranges,
)
from mcexp.experiment.evaluate import evaluate_policy, evaluate_trials, proxy_trials, trial_poses
from mcexp.experiment.jobfolder import (
    check_out,
    find_jobs,
    has_frames,
    has_proxy_trials,
    read_config,
    read_frames,
    read_metrics,
    read_trials,
    trial_frames,
    write_csv,
)
from mcexp.experiment.objective import Objective
from mcexp.experiment.replay import load_job
from mcexp.sim.rollout import Simulator

__all__ = [
    "PROXY_CONFIG",
    "TRIALS",
    "in_both_worlds",
    "main",
    "proxy_ranges",
    "side_by_side",
    "transfer",
]

PROXY_CONFIG = Path(__file__).resolve().parents[2] / "conf" / "world" / "proxy.yaml"
KEYS = ("study", "task", "chamfer_ratio", "method", "seed", "mu", "eval_mu", "frame")
TRIALS = "trials_proxy.csv"
"""This study's own table (one row per job and trial) in its output folder: not a job folder's
file, though named like a job's proxy trials, whose columns it repeats."""
GAP_STREAM = 2
"""The one-at-a-time set-point noise draws from ``default_rng([eval.seed, seed,
GAP_STREAM])``."""

PROG = "mcexp transfer"


def proxy_ranges(overrides: dict | None = None) -> dict:
    """The proxy world's config (``conf/world/proxy.yaml`` over the schema), with
    ``overrides``; a bad key or value raises ConfigError naming it."""
    base = OmegaConf.merge(OmegaConf.structured(WorldConfig), OmegaConf.load(PROXY_CONFIG))
    for key, value in (overrides or {}).items():
        if key not in base:
            accepted = ", ".join(k for k in base if k != "name")
            raise ConfigError(f"world.{key}: unknown range; accepted: {accepted}")
        try:
            base[key] = value
        except Exception as err:  # omegaconf's type check
            raise ConfigError(f"world.{key}={value!r}: must be a number") from err
    world_ranges(OmegaConf.create({"world": base}))  # refuses a bad range, naming it
    return OmegaConf.to_container(base)


def job_cfg(job: Path, world: dict):
    """The job's config with the proxy world (the job's own, if it was tested in one)."""
    cfg = read_config(job)
    if cfg.world.name != "proxy":
        cfg.world = world
    return cfg


def _keys(job: Path) -> dict:
    metrics = read_metrics(job).to_json()
    return {"sweep": job.parent.name, "job": job.name, **{k: metrics[k] for k in KEYS}}


def transfer(
    paths, out: str | Path = "results/transfer", *, world: dict | None = None, with_gaps=False
) -> dict:
    """Test every finished job under ``paths`` in the proxy world; returns the summary."""
    started = time.perf_counter()
    world = world or proxy_ranges()
    out = Path(out)
    trial_rows, gap_rows, reproduced, compared = [], [], 0, 0
    jobs = find_jobs(paths)
    for job in jobs:
        cfg = job_cfg(job, world)
        keys = _keys(job)
        _, scene, dmp, theta, _, goal = load_job(job)
        with Simulator(scene) as sim:
            poses, physics, _ = proxy_trials(cfg, scene.params, scene.params.timestep)
            test = Objective(sim, dmp, poses, goal, params=cost_params(cfg), physics=physics)
            rows, traj = evaluate_trials(test, theta, criteria(cfg))
            checkpoint.save_npz(
                out / "frames" / f"{job.parent.name}__{job.name}.npz", trial_frames(traj)
            )
            columns = physics.as_columns()
            for i, row in enumerate(rows):
                row.update({k: v[i].item() for k, v in columns.items()})
            if has_proxy_trials(job):
                compared += 1
                mine = read_trials(job, "proxy")["success"].astype(bool).to_numpy()
                reproduced += int(np.array_equal(mine, [r["success"] for r in rows]))
            trial_rows += [{**keys, **row} for row in rows]
            if with_gaps:
                gap_rows += _gap_rows(cfg, keys, sim, dmp, theta, goal, job)
    write_csv(out / TRIALS, trial_rows)
    if with_gaps:
        write_csv(out / "gaps.csv", gap_rows)
    summary = {
        "world": world,
        "jobs": len(jobs),
        "sweeps": sorted({j.parent.name for j in jobs}),
        "gaps": bool(with_gaps),
        "own_proxy_trials_compared": compared,
        "own_proxy_trials_reproduced": reproduced,
        "wall_s": time.perf_counter() - started,
    }
    checkpoint.save_json(out / "transfer.json", summary)
    return summary


def _gap_rows(cfg, keys, sim, dmp, theta, goal, job: Path) -> list[dict]:
    """One row per range and extreme: the policy's successes with that range alone there."""
    ranges = world_ranges(cfg)
    unc = pose_uncertainty(cfg)
    scene = sim.scene
    poses = trial_poses([cfg.eval.seed, cfg.seed], unc, scene.params, cfg.eval.trials)
    sim_trials = read_trials(job)
    sim_success = int(sim_trials["success"].astype(str).str.lower().isin(["true", "1"]).sum())
    rows = []
    for key in WorldRanges.keys():
        for level, value in extremes(ranges, key):
            rng = np.random.default_rng([cfg.eval.seed, cfg.seed, GAP_STREAM])
            physics, bias = physics_at(key, value, len(poses), scene.params.timestep, rng)
            moved = apply_bias(poses, bias, unc.lever(scene.params))
            test = Objective(sim, dmp, moved, goal, params=cost_params(cfg), physics=physics)
            result = evaluate_policy(test, theta, criteria(cfg))
            rows.append(
                {
                    **keys,
                    "key": key,
                    "level": level,
                    "value": value,
                    "success": int(sum(r["success"] for r in result)),
                    "trials": len(result),
                    "sim_success": sim_success,
                }
            )
    return rows


def in_both_worlds(job_dir: str | Path, trial: int = 0, world: dict | None = None):
    """Trial ``trial`` of a job in sim and in the proxy: ``(scene, (sim, proxy)
    trajectories, (sim, proxy) outcomes)`` (each outcome a :class:`~mcexp.sim.success.Outcome`
    of one rollout)."""
    from mcexp.sim.success import judge

    job_dir = Path(job_dir)
    cfg = job_cfg(job_dir, world or proxy_ranges())
    _, scene, dmp, theta, _, goal = load_job(job_dir)
    if not 0 <= trial < cfg.eval.trials:
        raise ValueError(f"trial must be in [0, {cfg.eval.trials}), got {trial}")
    unc = pose_uncertainty(cfg)
    poses = trial_poses([cfg.eval.seed, cfg.seed], unc, scene.params, cfg.eval.trials)
    moved, physics, _ = proxy_trials(cfg, scene.params, scene.params.timestep)
    with Simulator(scene) as sim:
        test = Objective(sim, dmp, poses[trial : trial + 1], goal)
        controls = test.controls(np.asarray(theta)[None])
        plain = sim.rollout(controls, poses[trial])
        proxy = sim.rollout(controls, moved[trial], physics.take([trial]))
    c = criteria(cfg)
    return scene, (plain, proxy), (judge(plain, scene.params, c), judge(proxy, scene.params, c))


def side_by_side(
    job_dir: str | Path,
    path: str | Path,
    trial: int = 0,
    *,
    transferred: str | Path | None = None,
    fps: float = 25.0,
    width: int = 320,
    height: int = 240,
) -> tuple[Path, tuple[str, str]]:
    """A video of trial ``trial`` in sim (left) and in the proxy (right), the same policy and
    hole estimate; returns the path and the two outcomes' reasons.

    Rendered from the saved frames (the job's ``frames.npz`` and, in ``transferred``, the
    transfer stage's ``frames/<sweep>__<job>.npz``) where both exist; otherwise the trial is
    simulated in both worlds for the video."""
    from mcexp.sim.render import render_frames, render_saved, save_video

    job_dir = Path(job_dir)
    name = None
    if transferred is not None:
        name = Path(transferred) / "frames" / f"{job_dir.parent.name}__{job_dir.name}.npz"
    if name is not None and name.exists() and has_frames(job_dir):
        saved = [read_frames(job_dir), checkpoint.load_npz(name)]
        scene = load_job(job_dir)[1]
        frames = [render_saved(scene, f, trial, width=width, height=height) for f in saved]
        reasons = (
            str(read_trials(job_dir).loc[trial, "reason"]),
            str(_proxy_reason(transferred, job_dir, trial)),
        )
    else:
        scene, trajs, outcomes = in_both_worlds(job_dir, trial)
        stride = max(1, round(1.0 / (fps * scene.params.timestep)))
        frames = [render_frames(scene, t, stride=stride, width=width, height=height) for t in trajs]
        reasons = (str(outcomes[0].reason[0]), str(outcomes[1].reason[0]))
    gap = np.full((frames[0].shape[0], height, 8, 3), 255, dtype=np.uint8)
    video = save_video(path, np.concatenate([frames[0], gap, frames[1]], axis=2), fps=fps)
    return video, reasons


def _proxy_reason(transferred, job_dir: Path, trial: int) -> str:
    trials = pd.read_csv(Path(transferred) / TRIALS)
    mine = trials[(trials["sweep"] == job_dir.parent.name) & (trials["job"] == job_dir.name)]
    return mine.set_index("trial").loc[trial, "reason"]


def _parse_set(items: list[str]) -> dict:
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep:
            raise ConfigError(f"--set {item!r}: must be KEY=VALUE, e.g. --set kc=0.3")
        try:
            out[key] = float(value)
        except ValueError:
            raise ConfigError(f"world.{key}={value!r}: must be a number") from None
    return out


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.split("\n")[2])
    parser.add_argument("paths", nargs="+", help="sweep or job folders written by python -m mcexp")
    parser.add_argument("--out", default="results/transfer", help="output folder")
    parser.add_argument("--gaps", action="store_true", help="one range at a time, at its ends")
    parser.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE", help="change a proxy range"
    )
    args = parser.parse_args(argv)
    check_out(PROG, args.out)
    try:
        world = proxy_ranges(_parse_set(args.set))
    except ConfigError as err:
        refuse(PROG, str(err))
    refuse_missing(PROG, args.paths, "a sweep or job folder")
    if not find_jobs(args.paths):
        refuse(
            PROG,
            f"no finished job folder (with metrics.json) under {', '.join(args.paths)}",
        )
    summary = transfer(args.paths, args.out, world=world, with_gaps=args.gaps)
    print(
        f"{summary['jobs']} jobs tested in the proxy world in {summary['wall_s']:.0f} s "
        f"-> {Path(args.out) / TRIALS}"
        + (f" and {Path(args.out) / 'gaps.csv'}" if args.gaps else "")
    )


if __name__ == "__main__":
    main()
