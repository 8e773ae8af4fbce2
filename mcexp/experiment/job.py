"""One job of the Hydra app: train, evaluate and write a job folder; resumable.

The job folder holds ``config.yaml`` (the resolved config), ``checkpoint.json/.npz`` (after
every update), and at the end ``policy.npz``, ``curve.csv``, ``trials.csv`` (the test trials in
the model's world), ``trials_proxy.csv`` (the same trials in the proxy world, when
``world=proxy``) and, written last as the mark of completion, ``metrics.json``.  Every file is
written atomically.

Run again with the same config, a complete job is skipped, an interrupted one resumes from
its last checkpoint (same numbers as an uninterrupted run), and a job whose checkpoint or
results are corrupt, or were made with another config, starts afresh.
"""

from __future__ import annotations

import hashlib
import json
import logging
import subprocess
import time
from importlib import metadata
from pathlib import Path

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from mcexp.core.dmp import DMP
from mcexp.core.optim import make_optimizer
from mcexp.core.uncertainty import sample_hole_poses
from mcexp.core.world import TrialPhysics, apply_bias, sample_bias, sample_physics
from mcexp.experiment import checkpoint
from mcexp.experiment.config import (
    cost_params,
    criteria,
    pose_uncertainty,
    threads_for_job,
    validate,
    world_ranges,
)
from mcexp.experiment.evaluate import evaluate_policy, trial_poses
from mcexp.experiment.jobfolder import write_csv
from mcexp.experiment.objective import Objective
from mcexp.experiment.train import FLAT, TrainState, improvement, train
from mcexp.sim.rollout import Simulator
from mcexp.sim.scene import build_scene

__all__ = ["run_job"]

log = logging.getLogger(__name__)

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
        names = ["curve.csv", "trials.csv"]
        if metrics.get("world") == "proxy":
            names.append("trials_proxy.csv")
        for name in names:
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
        best = extra["best"]
        state = TrainState(opt, rng, curve)
        if best is not None:
            state.best_theta = np.array(best["theta"], dtype=float)
            state.best_cost = float(best["cost"])
        return state, float(extra.get("wall_s", 0.0))
    except (checkpoint.CheckpointError, KeyError, TypeError) as err:
        log.warning("unusable checkpoint in %s (%s): starting afresh", out, err)
        return None


def _versions() -> dict:
    out = {}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def _git_commit() -> str | None:
    root = Path(__file__).resolve().parents[2]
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


PROXY_STREAM = 1
"""The proxy's draws come from ``default_rng([eval.seed, seed, PROXY_STREAM])``: independent of
the trial poses (``[eval.seed, seed]``), so a trial has the same hole in both worlds."""


def proxy_trials(cfg, geometry, timestep: float) -> tuple[np.ndarray, TrialPhysics, np.ndarray]:
    """The proxy's test trials of ``(eval.seed, seed)``: hole poses ``(trials, 3)`` (the sim
    trials moved by the run's camera bias), each trial's physics, and the bias ``(3,)``."""
    unc, ranges = pose_uncertainty(cfg), world_ranges(cfg)
    poses = trial_poses([cfg.eval.seed, cfg.seed], unc, geometry, cfg.eval.trials)
    rng = np.random.default_rng([cfg.eval.seed, cfg.seed, PROXY_STREAM])
    bias = sample_bias(rng, ranges)
    physics = sample_physics(rng, ranges, cfg.eval.trials, timestep)
    return apply_bias(poses, bias, unc.lever(geometry)), physics, bias


def _evaluate(cfg, scene, sim, dmp, theta, goal, cost, out: Path, proxy: bool = False):
    """The policy on the paired test trials of ``(eval.seed, seed)`` in the world ``scene``
    (and, with ``proxy``, the proxy's physics): every method trained with one seed faces the
    same trials, and each training seed its own held-out set."""
    physics = None
    if proxy:
        poses, physics, _ = proxy_trials(cfg, scene.params, scene.params.timestep)
    else:
        poses = trial_poses(
            [cfg.eval.seed, cfg.seed], pose_uncertainty(cfg), scene.params, cfg.eval.trials
        )
    test = Objective(sim, dmp, poses, goal, params=cost, physics=physics)
    rows = evaluate_policy(test, theta, criteria(cfg))
    if physics is not None:
        columns = physics.as_columns()
        for i, row in enumerate(rows):
            row.update({k: v[i].item() for k, v in columns.items()})
    if cfg.eval.video and not proxy:
        from mcexp.experiment.replay import render_trial

        render_trial(scene, test, theta, 0, out / "trial0.mp4")
    return rows


def training_physics(cfg, n: int, timestep: float) -> TrialPhysics | None:
    """The scenarios' physics: drawn from the world's ranges for ``robust_dr`` (its own stream
    of the seed, so its hole poses are robust's), the model's otherwise."""
    if cfg.method.name != "robust_dr":
        return None
    stream = np.random.SeedSequence(cfg.seed).spawn(3)[2]
    return sample_physics(np.random.default_rng(stream), world_ranges(cfg), n, timestep)


def exploration(dmp: DMP, sigma: float) -> np.ndarray:
    """Per-weight exploration ``(K·P,)`` that moves the controls by up to ``sigma`` (m) per
    standard deviation: ``sigma / max_t |M_j(t)|`` for every weight of basis ``j``."""
    return np.tile(sigma / dmp.mode_peaks(), dmp.n_dims)


def optimizer_options(o) -> dict:
    """The options of ``optimizer`` (its config group) that its class takes."""
    if o.name == "cmaes":
        return dict(o.options)
    return {
        "eliteness": o.eliteness,
        "covariance_decay": o.covariance_decay,
        "adapt_covariance": o.adapt_covariance,
        "elitist": o.elitist,
    }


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
    m, o, policy = cfg.method, cfg.optimizer, cfg.policy
    scenario_seed, optimizer_seed = np.random.SeedSequence(cfg.seed).spawn(2)
    estimate = scene.nominal_pose()
    poses = (
        estimate[None]
        if m.name == "base"
        else sample_hole_poses(
            np.random.default_rng(scenario_seed), pose_uncertainty(cfg), params, m.scenarios
        )
    )
    goal = scene.insertion_goal(estimate).ravel()
    dmp = DMP(4, policy.n_basis, policy.duration, policy.dt, alpha=policy.alpha)
    cost = cost_params(cfg)
    threads = threads_for_job(cfg, parallel_jobs)
    physics = training_physics(cfg, poses.shape[0], params.timestep)
    proxy = cfg.world.name == "proxy"

    with Simulator(scene, nthread=threads) as sim:
        objective = Objective(sim, dmp, poses, goal, params=cost, physics=physics)
        resumed = _resume(out, digest)
        if resumed is None:
            opt = make_optimizer(
                o.name,
                np.zeros(dmp.n_weights),
                exploration(dmp, o.sigma),
                popsize=o.rollouts,
                **optimizer_options(o),
            )
            state, earlier = TrainState(opt, np.random.default_rng(optimizer_seed)), 0.0
        else:
            state, earlier = resumed
            log.info("%s: resuming after update %d", out, state.updates_done)

        def save(st: TrainState) -> None:
            checkpoint.save_optimizer(
                out / "checkpoint",
                st.optimizer,
                st.rng,
                extra={
                    "config_digest": digest,
                    "curve": st.curve,
                    "best": None
                    if st.best_theta is None
                    else {"theta": st.best_theta.tolist(), "cost": st.best_cost},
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
        theta = state.best_theta.reshape(dmp.shape)
        final = objective.evaluate(theta[None])
        world = params if cfg.eval.mu is None else params.with_(mu=cfg.eval.mu)
        if world == params:
            rows = _evaluate(cfg, scene, sim, dmp, theta, goal, cost, out)
            if proxy:
                proxy_rows = _evaluate(cfg, scene, sim, dmp, theta, goal, cost, out, True)
    if world != params:
        world_scene = build_scene(world)
        with Simulator(world_scene, nthread=threads) as world_sim:
            rows = _evaluate(cfg, world_scene, world_sim, dmp, theta, goal, cost, out)
            if proxy:
                proxy_rows = _evaluate(
                    cfg, world_scene, world_sim, dmp, theta, goal, cost, out, True
                )

    s = poses.shape[0]
    simulated = state.updates_done * (o.rollouts + 1) * s + s + len(rows) * (1 + proxy)
    start = state.curve[0]["mean_total"]
    checkpoint.save_npz(
        out / "policy.npz",
        {
            "theta": theta,
            "u0": sim.u0.ravel(),
            "uT": goal,
            "dt": policy.dt,
            "duration": policy.duration,
            "n_basis": policy.n_basis,
            "n_dims": 4,
            "alpha": policy.alpha,
            "width": dmp.width,
            "physics_timestep": scene.params.timestep,
            "scenario_poses": poses,
        },
    )
    write_csv(out / "curve.csv", state.curve)
    write_csv(out / "trials.csv", rows)
    if proxy:
        write_csv(out / "trials_proxy.csv", proxy_rows)
    reasons = pd.Series([r["reason"] for r in rows]).value_counts().to_dict()
    metrics = {
        "study": cfg.study,
        "task": cfg.task.name,
        "method": m.name,
        "optimizer": o.name,
        "exploration_mm": o.sigma * 1e3,
        "elitist": bool(o.name == "pibb" and o.elitist),
        "chamfer_ratio": cfg.task.chamfer_ratio,
        "mu": cfg.task.mu,
        "mu_hole": cfg.task.mu_hole,
        "eval_mu": cfg.task.mu if cfg.eval.mu is None else cfg.eval.mu,
        "scenarios": s,
        "success": int(sum(r["success"] for r in rows)),
        "trials": len(rows),
        "reasons": {str(k): int(v) for k, v in reasons.items()},
        "world": str(cfg.world.name),
        "success_proxy": int(sum(r["success"] for r in proxy_rows)) if proxy else None,
        "final_cost": {
            k: float(v[0] @ objective.weights)
            for k, v in {**final.components, "total": final.total}.items()
        },
        "frame": str(cfg.uncertainty.frame),
        "start_cost": start,
        "best_cost": state.best_cost,
        "mean_final_cost": state.curve[-1]["mean_total"],
        "improvement": improvement(state.curve),
        "flat_curve": improvement(state.curve) < FLAT,
        "crossed_fraction": float(np.mean([r["crossed_fraction"] for r in rows])),
        "max_rotation_deg": float(np.max([r["max_rotation_deg"] for r in rows])),
        "mean_squeeze_N": float(np.mean([r["mean_squeeze_N"] for r in rows])),
        "updates": state.updates_done,
        "converged": state.updates_done < o.updates,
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
        "%s: %d/%d successes after %d updates",
        out,
        metrics["success"],
        len(rows),
        state.updates_done,
    )
    return metrics
