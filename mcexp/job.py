"""One job of the Hydra app: train, evaluate and write a job folder; resumable.

The job folder holds ``config.yaml`` (the resolved config), ``checkpoint.json/.npz`` (after
every update), and at the end ``policy.npz``, ``curve.csv``, ``trials.csv`` and, written last
as the mark of completion, ``metrics.json``.  Every file is written atomically.

Run again with the same config, a complete job is skipped, an interrupted one resumes from
its last checkpoint (same numbers as an uninterrupted run), and a job whose checkpoint or
results are corrupt, or were made with another config, starts afresh.
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
import subprocess
import time
from importlib import metadata
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from mcexp import checkpoint
from mcexp.config import cost_params, criteria, threads_for_job, validate
from mcexp.dmp import DMP
from mcexp.evaluate import evaluate_policy, trial_poses
from mcexp.objective import Objective
from mcexp.optim import make_optimizer
from mcexp.rollout import Simulator
from mcexp.scene import build_scene
from mcexp.train import TrainState, pose_sigma, sample_poses, train

__all__ = ["RESULT_FILES", "load_policy", "run_job"]

log = logging.getLogger(__name__)

RESULT_FILES = ("config.yaml", "policy.npz", "curve.csv", "trials.csv", "metrics.json")
_PACKAGES = ("mcexp", "mujoco", "dm-control", "numpy", "hydra-core", "cma", "pandas")


def _digest(resolved: dict) -> str:
    return hashlib.sha256(json.dumps(resolved, sort_keys=True).encode()).hexdigest()[:16]


def _complete(out: Path, digest: str) -> dict | None:
    """The metrics of a finished job made with this config, else None."""
    try:
        metrics = checkpoint.load_json(out / "metrics.json")
        if metrics.get("config_digest") != digest:
            return None
        checkpoint.load_npz(out / "policy.npz")
        for name in ("curve.csv", "trials.csv"):
            pd.read_csv(out / name)
    except (checkpoint.CheckpointError, OSError, ValueError, AttributeError):
        return None
    return metrics


def _resume(out: Path, digest: str) -> tuple[TrainState, float] | None:
    """Training state and elapsed seconds from the job's checkpoint, if usable."""
    if not (out / "checkpoint.json").exists():
        return None
    try:
        opt, rng, extra = checkpoint.load_optimizer(out / "checkpoint")
        if extra.get("config_digest") != digest or rng is None:
            log.warning("checkpoint in %s was made with another config: starting afresh", out)
            return None
        curve = list(extra["curve"])
        if len(curve) != opt.updates:
            raise checkpoint.CheckpointError("curve and optimizer disagree")
        return TrainState(opt, rng, curve), float(extra.get("wall_s", 0.0))
    except (checkpoint.CheckpointError, KeyError, TypeError) as err:
        log.warning("unusable checkpoint in %s (%s): starting afresh", out, err)
        return None


def _write_csv(path: Path, rows: list[dict]) -> None:
    buf = io.StringIO()
    pd.DataFrame(rows).to_csv(buf, index=False)
    checkpoint.atomic_write_bytes(path, buf.getvalue().encode())


def _versions() -> dict:
    out = {}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def _git_commit() -> str | None:
    root = Path(__file__).resolve().parents[1]
    try:
        proc = subprocess.run(
            ["git", "-C", str(root), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return proc.stdout.strip() or None


def load_policy(path: str | Path) -> tuple[DMP, np.ndarray, np.ndarray, np.ndarray]:
    """``(dmp, theta, u0, uT)`` from a job's ``policy.npz``: enough to replay the controls."""
    data = checkpoint.load_npz(path)
    dmp = DMP(
        int(data["n_dims"]),
        int(data["n_basis"]),
        float(data["duration"]),
        float(data["dt"]),
        alpha=float(data["alpha"]),
        width=float(data["width"]),
    )
    return dmp, data["theta"], data["u0"], data["uT"]


def _evaluate(cfg, scene, sim, dmp, theta, goal, costs_cfg, out: Path) -> list[dict]:
    """The policy on the paired test trials of ``eval.seed`` in the world ``scene``."""
    sigma = pose_sigma(cfg.uncertainty.sigma_xy, cfg.uncertainty.sigma_theta_deg)
    poses = trial_poses(cfg.eval.seed, scene.nominal_pose(), sigma, cfg.eval.trials)
    test = Objective(sim, dmp, poses, goal, params=costs_cfg)
    rows = evaluate_policy(test, theta, criteria(cfg))
    if cfg.eval.video:
        from mcexp.replay import render_trial

        render_trial(scene, test, theta, 0, out / "trial0.mp4")
    return rows


def run_job(
    cfg: DictConfig, out: str | Path, *, parallel_jobs: int = 1, progress: bool | None = None
) -> dict:
    """Train and evaluate the policy of ``cfg`` into the folder ``out``; returns metrics."""
    out = Path(out)
    params = validate(cfg)
    resolved = OmegaConf.to_container(cfg, resolve=True)
    resolved.pop("hydra", None)
    digest = _digest(resolved)
    done = _complete(out, digest)
    if done is not None:
        log.info("%s is complete: skipped", out)
        return {**done, "skipped": True}
    started = time.perf_counter()
    checkpoint.atomic_write_bytes(out / "config.yaml", OmegaConf.to_yaml(resolved).encode())

    scene = build_scene(params)
    m, o, p, u = cfg.method, cfg.optimizer, cfg.policy, cfg.uncertainty
    scenario_seed, optimizer_seed = np.random.SeedSequence(cfg.seed).spawn(2)
    estimate = scene.nominal_pose()
    sigma = pose_sigma(u.sigma_xy, u.sigma_theta_deg)
    poses = (
        estimate[None]
        if m.name == "base"
        else sample_poses(np.random.default_rng(scenario_seed), estimate, sigma, m.scenarios)
    )
    goal = scene.grasp_controls(scene.target_pose(estimate)).ravel()
    dmp = DMP(4, p.n_basis, p.duration, p.dt, alpha=p.alpha)
    costs_cfg = cost_params(cfg)
    threads = threads_for_job(cfg, parallel_jobs)

    with Simulator(scene, nthread=threads) as sim:
        objective = Objective(sim, dmp, poses, goal, params=costs_cfg)
        resumed = _resume(out, digest)
        if resumed is None:
            extra = (
                dict(o.options)
                if o.name == "cmaes"
                else {
                    "eliteness": o.eliteness,
                    "covariance_decay": o.covariance_decay,
                    "adapt_covariance": o.adapt_covariance,
                }
            )
            opt = make_optimizer(
                o.name, np.zeros(dmp.n_weights), o.sigma, popsize=o.rollouts, **extra
            )
            state, earlier = TrainState(opt, np.random.default_rng(optimizer_seed)), 0.0
        else:
            state, earlier = resumed
            log.info("%s: resuming after update %d", out, state.update)

        def save(st: TrainState) -> None:
            checkpoint.save_optimizer(
                out / "checkpoint",
                st.optimizer,
                st.rng,
                extra={
                    "config_digest": digest,
                    "curve": st.curve,
                    "wall_s": earlier + time.perf_counter() - started,
                },
            )

        train(
            objective,
            state,
            updates=o.updates,
            tol=o.tol,
            patience=o.patience,
            on_update=save,
            progress=progress,
        )
        theta = state.optimizer.mean.reshape(dmp.shape)
        final = objective.evaluate(theta[None])
        world = params if cfg.eval.mu is None else params.with_(mu=cfg.eval.mu)
        if world == params:
            rows = _evaluate(cfg, scene, sim, dmp, theta, goal, costs_cfg, out)
    if world != params:
        world_scene = build_scene(world)
        with Simulator(world_scene, nthread=threads) as world_sim:
            rows = _evaluate(cfg, world_scene, world_sim, dmp, theta, goal, costs_cfg, out)

    s = poses.shape[0]
    simulated = state.update * (o.rollouts + 1) * s + s + len(rows)
    checkpoint.save_npz(
        out / "policy.npz",
        {
            "theta": theta,
            "u0": sim.u0.ravel(),
            "uT": goal,
            "dt": p.dt,
            "duration": p.duration,
            "n_basis": p.n_basis,
            "n_dims": 4,
            "alpha": p.alpha,
            "width": dmp.width,
            "physics_timestep": scene.params.timestep,
            "scenario_poses": poses,
        },
    )
    _write_csv(out / "curve.csv", state.curve)
    _write_csv(out / "trials.csv", rows)
    reasons = pd.Series([r["reason"] for r in rows]).value_counts().to_dict()
    metrics = {
        "study": cfg.study,
        "task": cfg.task.name,
        "method": m.name,
        "optimizer": o.name,
        "chamfer_ratio": cfg.task.chamfer_ratio,
        "mu": cfg.task.mu,
        "mu_hole": cfg.task.mu_hole,
        "eval_mu": cfg.task.mu if cfg.eval.mu is None else cfg.eval.mu,
        "scenarios": s,
        "success": int(sum(r["success"] for r in rows)),
        "trials": len(rows),
        "reasons": {str(k): int(v) for k, v in reasons.items()},
        "final_cost": {
            k: float(v[0] @ objective.weights)
            for k, v in {**final.components, "total": final.total}.items()
        },
        "crossed_fraction": float(np.mean([r["crossed_fraction"] for r in rows])),
        "max_rotation_deg": float(np.max([r["max_rotation_deg"] for r in rows])),
        "mean_squeeze_N": float(np.mean([r["mean_squeeze_N"] for r in rows])),
        "updates": state.update,
        "converged": state.update < o.updates,
        "rollouts_simulated": int(simulated),
        "diverged_rollouts": int(sum(row["diverged"] for row in state.curve)),
        "seed": cfg.seed,
        "eval_seed": cfg.eval.seed,
        "threads": threads,
        "wall_s": earlier + time.perf_counter() - started,
        "finished_at": time.time(),
        "versions": _versions(),
        "git_commit": _git_commit(),
        "config_digest": digest,
    }
    checkpoint.save_json(out / "metrics.json", metrics)
    log.info(
        "%s: %d/%d successes after %d updates", out, metrics["success"], len(rows), state.update
    )
    return metrics
