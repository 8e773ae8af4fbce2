"""One job of the Hydra app: train, evaluate and write a job folder; resumable.

The job folder (:mod:`mcexp.experiment.jobfolder`) holds the resolved config from the start,
the training checkpoint after every update, and at the end the
:class:`~mcexp.experiment.jobfolder.JobResult`: the policy, the learning curve, the test
trials (in the model's world, and in the proxy world with ``world=proxy``), the nominal
rollout, the trials' frames and, written last as the mark of completion, the
:class:`~mcexp.experiment.result.Metrics`.  Every file is written atomically.

Run again with the same config, a complete job is skipped, an interrupted one resumes from
its last checkpoint (same numbers as an uninterrupted run), and a job whose checkpoint or
results are corrupt, or were made with another config, starts afresh.

A method that trains nothing (:data:`~mcexp.experiment.config.UNTRAINED`: the straight
insertion, the spiral search) skips the training and writes the same folder
(:func:`untrained_setup`): no checkpoint, a learning curve without rows, ``updates`` 0, its
test rollouts as the rollouts simulated and the optimiser ``none``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from mcexp.core.costs import COMPONENTS, CostParams
from mcexp.core.dmp import DMP
from mcexp.core.spiral import SetPoints, SpiralRule, spiral_for, spiral_setpoints
from mcexp.core.uncertainty import sample_hole_poses
from mcexp.core.world import TrialPhysics, sample_physics
from mcexp.experiment import checkpoint
from mcexp.experiment.config import (
    UNTRAINED,
    cost_params,
    criteria,
    optimizer_name,
    policy_dmp,
    pose_uncertainty,
    spiral_rule,
    threads_for_job,
    validate,
    world_ranges,
)
from mcexp.experiment.evaluate import (
    evaluate_trials,
    evaluation_metrics,
    proxy_trials,
    trial_poses,
)
from mcexp.experiment.jobfolder import (
    JobResult,
    load_training,
    nominal_arrays,
    save_training,
    trial_frames,
    write_config,
)
from mcexp.experiment.objective import Objective
from mcexp.experiment.provenance import git_commit, versions
from mcexp.experiment.result import (
    Identity,
    Metrics,
    Policy,
    Run,
    Setting,
    Training,
)
from mcexp.experiment.train import FLAT, TrainState, improvement, train
from mcexp.sim.rollout import Simulator
from mcexp.sim.scene import Scene, SceneParams, build_scene

__all__ = [
    "Setup",
    "build",
    "evaluate_trained",
    "make_optimizer",
    "run_job",
    "start_weights",
    "train_job",
    "untrained_setup",
    "write_results",
]

log = logging.getLogger(__name__)

_PACKAGES = ("mcexp", "mujoco", "dm-control", "numpy", "hydra-core", "cma", "pandas")


ADDED_KEYS = {("rl", "hold"): 1}
"""Config keys added after jobs were recorded, with the value every such job ran at: a job's
digest leaves the key out where it has that value, so that a job finished before the key
existed is still complete under it (not trained again), and any other value is a new job."""


def _digest(resolved: dict) -> str:
    """The first 16 hex digits of the SHA-256 of the resolved config (``hydra`` left out by the
    caller), without :data:`ADDED_KEYS` at their earlier value."""
    kept = dict(resolved)
    for (group, key), value in ADDED_KEYS.items():
        section = kept.get(group)
        if isinstance(section, dict) and key in section and section[key] == value:
            kept[group] = {k: v for k, v in section.items() if k != key}
    return hashlib.sha256(json.dumps(kept, sort_keys=True).encode()).hexdigest()[:16]


def _complete(out: Path, digest: str) -> Metrics | None:
    """The metrics of a finished job made with this config, else None."""
    try:
        result = JobResult.read(out)
    except (checkpoint.CheckpointError, OSError, ValueError, AttributeError, TypeError):
        return None
    return result.metrics if result.metrics.run.config_digest == digest else None


def _resume(out: Path, digest: str) -> tuple[TrainState, float] | None:
    """Training state and elapsed seconds from the job's checkpoint, if usable."""
    try:
        loaded = load_training(out)
        if loaded is None:
            return None
        opt, rng, extra = loaded
        if extra.get("config_digest") != digest or rng is None:
            log.warning("checkpoint in %s was made with another config: starting afresh", out)
            return None
        curve = list(extra["curve"])
        if len(curve) != opt.updates:
            raise checkpoint.CheckpointError("curve and optimizer disagree")
        best = extra["best"]
        incumbents = [np.array(t, dtype=float) for t in extra.get("incumbents", [])]
        if len(incumbents) != len(curve):
            raise checkpoint.CheckpointError("curve and incumbents disagree")
        state = TrainState(opt, rng, curve, incumbents=incumbents)
        if best is not None:
            state.best_theta = np.array(best["theta"], dtype=float)
            state.best_cost = float(best["cost"])
        return state, float(extra.get("wall_s", 0.0))
    except (checkpoint.CheckpointError, KeyError, TypeError) as err:
        log.warning("unusable checkpoint in %s (%s): starting afresh", out, err)
        return None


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
    rows, traj = evaluate_trials(test, theta, criteria(cfg))
    if not proxy:
        # The untrained straight insertion (Θ = 0) on the same trials: how much of a
        # policy's count its training decides (a set-point policy's: the config's DMP).
        straight = rows
        if cfg.method.name != "straight":
            if not isinstance(dmp, DMP):
                test = Objective(sim, policy_dmp(cfg), poses, goal, params=cost, physics=physics)
            straight = evaluate_trials(test, np.zeros_like(theta), criteria(cfg))[0]
        for row, s in zip(rows, straight, strict=True):
            row["straight_success"] = s["success"]
    if physics is not None:
        columns = physics.as_columns()
        for i, row in enumerate(rows):
            row.update({k: v[i].item() for k, v in columns.items()})
    if cfg.eval.video and not proxy:
        from mcexp.experiment.replay import render_trial

        render_trial(scene, test, theta, 0, out / "trial0.mp4")
    return rows, traj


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


@dataclass
class Setup:
    """What a job builds from its config before training: the scene (its parameters), the
    scenarios (hole poses and, for robust_dr, physics), the DMP (the spiral's set points,
    :func:`untrained_setup`), its goal and the cost."""

    params: SceneParams
    scene: Scene
    poses: np.ndarray
    physics: TrialPhysics | None
    dmp: DMP | SetPoints
    goal: np.ndarray
    cost: CostParams


def build(cfg: DictConfig, params: SceneParams) -> Setup:
    """The scene, the training scenarios (base: the estimate alone; robust: S poses drawn
    from the camera's error; robust_dr: those poses with physics from the world's ranges; an
    untrained method: none), the DMP and its goal (a full insertion at the estimate), and the
    cost's parameters."""
    scene = build_scene(params)
    scenario_seed = np.random.SeedSequence(cfg.seed).spawn(2)[0]
    estimate = scene.nominal_pose()
    if cfg.method.name in UNTRAINED:
        poses = np.zeros((0, 3))
    elif cfg.method.name == "base":
        poses = estimate[None]
    else:
        rng = np.random.default_rng(scenario_seed)
        poses = sample_hole_poses(rng, pose_uncertainty(cfg), params, cfg.method.scenarios)
    dmp = policy_dmp(cfg)
    return Setup(
        params=params,
        scene=scene,
        poses=poses,
        physics=training_physics(cfg, poses.shape[0], params.timestep),
        dmp=dmp,
        goal=scene.insertion_goal(estimate).ravel(),
        cost=cost_params(cfg, params),
    )


def start_weights(cfg: DictConfig, setup: Setup, u0: np.ndarray) -> np.ndarray:
    """The DMP weights ``(K·P,)`` a training starts from: ``method.start``.

    ``straight`` (and every method without ``method.start``: base plans for the estimate
    alone, so there is nothing to search): Θ = 0, the straight insertion.  ``spiral``: the
    spiral search that the spiral's rule makes for the camera's error on this scene
    (:class:`~mcexp.core.spiral.SpiralRule`'s defaults, ``method=spiral``'s), from the
    settled grasp's controls ``u0`` to the goal, projected onto the DMP in least squares
    (:meth:`mcexp.core.dmp.DMP.fit`).  Eight basis functions a control cannot follow the
    spiral's turns; what they keep is its descent, its push onto the fixture and its last,
    widest swing to one side and back, which the training then shapes."""
    if cfg.method.get("start", "straight") == "straight":
        return np.zeros(setup.dmp.n_weights)
    spiral = spiral_for(SpiralRule(), pose_uncertainty(cfg), setup.params)
    u = spiral_setpoints(spiral, np.ravel(u0), setup.goal, setup.dmp.times)
    return setup.dmp.fit(u, np.ravel(u0), setup.goal).ravel()


def make_optimizer(cfg: DictConfig, dmp: DMP, mean: np.ndarray | None = None):
    """The optimiser of ``cfg.optimizer`` (its ``_target_`` class with its own options),
    starting at ``mean`` (default Θ = 0, the straight insertion; a job passes
    :func:`start_weights`) with the per-weight exploration of ``optimizer.sigma``."""
    factory = instantiate(cfg.optimizer, _partial_=True, _convert_="all")
    start = np.zeros(dmp.n_weights) if mean is None else np.asarray(mean, dtype=float)
    return factory(mean=start, sigma=exploration(dmp, cfg.optimizer.sigma))


def untrained_setup(cfg: DictConfig, setup: Setup, sim: Simulator) -> Setup:
    """The setup of a method that trains nothing: the straight insertion's is the DMP itself
    (tested at Θ = 0); the spiral's replaces the DMP by its set points
    (:func:`~mcexp.core.spiral.spiral_setpoints`, at the DMP's times, from ``sim.u0`` to the
    goal), which give the same controls for any Θ."""
    if cfg.method.name != "spiral":
        return setup
    spiral = spiral_for(spiral_rule(cfg), pose_uncertainty(cfg), setup.params)
    log.info(
        "spiral: pitch %.1f mm, radius %.1f mm, %.2f turns, push %.1f mm",
        spiral.pitch * 1e3,
        spiral.radius * 1e3,
        spiral.turns,
        spiral.push * 1e3,
    )
    u = spiral_setpoints(spiral, sim.u0.ravel(), setup.goal, setup.dmp.times)
    return dataclasses.replace(setup, dmp=SetPoints(u, setup.dmp.dt, setup.dmp.n_basis))


def train_job(cfg, setup: Setup, sim: Simulator, out: Path, digest: str, started: float, progress):
    """Train (or resume) the job's policy, checkpointing after every update; returns the
    training state, the objective and the wall time of earlier runs of this job."""
    objective = Objective(
        sim, setup.dmp, setup.poses, setup.goal, params=setup.cost, physics=setup.physics
    )
    resumed = _resume(out, digest)
    if resumed is None:
        rng = np.random.default_rng(np.random.SeedSequence(cfg.seed).spawn(2)[1])
        start = start_weights(cfg, setup, sim.u0)
        state, earlier = TrainState(make_optimizer(cfg, setup.dmp, start), rng), 0.0
    else:
        state, earlier = resumed
        log.info("%s: resuming after update %d", out, state.updates_done)

    def save(st: TrainState) -> None:
        save_training(
            out,
            st.optimizer,
            st.rng,
            extra={
                "config_digest": digest,
                "curve": st.curve,
                "best": None
                if st.best_theta is None
                else {"theta": st.best_theta.tolist(), "cost": st.best_cost},
                "incumbents": [t.tolist() for t in st.incumbents],
                "wall_s": earlier + time.perf_counter() - started,
            },
        )

    b = cfg.budget
    train(
        objective,
        state,
        updates=b.updates,
        tol=b.tol,
        patience=b.patience,
        shrunk=b.shrunk,
        on_update=save,
        progress=progress,
    )
    return state, objective, earlier


def evaluate_trained(cfg, setup: Setup, sim: Simulator, theta, out: Path, threads: int):
    """The policy ``theta`` on the job's paired test trials in its test world (the training
    world, or ``eval.mu``'s) and, with ``world=proxy``, in the proxy, and its rollout at the
    estimated pose there, and the test trials' frames for videos: ``(rows, proxy_rows,
    nominal, frames)``."""
    proxy = cfg.world.name == "proxy"
    world = setup.params if cfg.eval.mu is None else setup.params.with_(mu=cfg.eval.mu)

    def both(scene, test_sim):
        args = (cfg, scene, test_sim, setup.dmp, theta, setup.goal, setup.cost, out)
        rows, traj = _evaluate(*args)
        proxy_rows = _evaluate(*args, True)[0] if proxy else None
        return rows, proxy_rows, _nominal(test_sim, setup, theta), trial_frames(traj)

    if world == setup.params:
        return both(setup.scene, sim)
    world_scene = build_scene(world)
    with Simulator(world_scene, nthread=threads) as world_sim:
        return both(world_scene, world_sim)


def _nominal(sim: Simulator, setup: Setup, theta) -> dict[str, np.ndarray]:
    """The policy's rollout at the estimated hole pose, as :data:`~mcexp.experiment.jobfolder.
    NOMINAL` stores it (what the report's and the notebooks' force and path figures read)."""
    controls = Objective(sim, setup.dmp, setup.scene.nominal_pose()[None], setup.goal).controls(
        np.asarray(theta)[None]
    )
    return nominal_arrays(sim.rollout(controls, setup.scene.nominal_pose()))


def _policy(cfg, setup: Setup, sim: Simulator, state: TrainState | None, theta) -> Policy:
    """What ``policy.npz`` keeps: enough to replay the controls without the config (an
    untrained method: no incumbents; the spiral: its set points)."""
    setpoints = isinstance(setup.dmp, SetPoints)
    return Policy(
        theta=theta,
        u0=sim.u0.ravel(),
        uT=setup.goal,
        dt=cfg.policy.dt,
        duration=cfg.policy.duration,
        n_basis=cfg.policy.n_basis,
        n_dims=4,
        alpha=cfg.policy.alpha,
        width=float(cfg.policy.width) if setpoints else setup.dmp.width,
        physics_timestep=setup.params.timestep,
        scenario_poses=setup.poses,
        incumbents=None
        if state is None
        else np.reshape(state.incumbents, (len(state.incumbents), -1)),
        controls=setup.dmp.controls if setpoints else None,
        start=None if state is None else _nonzero(start_weights(cfg, setup, sim.u0)),
    )


def _nonzero(theta: np.ndarray) -> np.ndarray | None:
    """``theta``, or None for Θ = 0 (the straight insertion, what a policy without a start
    means), so that a straight start's policy.npz is the file it was before starts."""
    return theta if np.any(theta) else None


def _training(cfg, state: TrainState, objective: Objective, theta, tested: int) -> Training:
    """The learning curve's summary, the incumbent's cost and the rollouts spent (``tested``:
    the test rollouts)."""
    final = objective.evaluate(theta[None])
    s = objective.poses.shape[0]
    per_update = (cfg.optimizer.popsize + 1) * s  # a checkpoint from before rows counted their own
    simulated = sum(row.get("simulated", per_update) for row in state.curve) + s + tested
    return Training(
        final_cost={
            k: float(v[0] @ objective.weights)
            for k, v in {**final.components, "total": final.total}.items()
        },
        start_cost=state.curve[0]["mean_total"],
        best_cost=state.best_cost,
        mean_final_cost=state.curve[-1]["mean_total"],
        improvement=improvement(state.curve),
        flat_curve=improvement(state.curve) < FLAT,
        updates=state.updates_done,
        converged=state.updates_done < cfg.budget.updates,
        rollouts_simulated=int(simulated),
        diverged_rollouts=int(sum(row["diverged"] for row in state.curve)),
    )


def _untrained(tested: int) -> Training:
    """An untrained method's :class:`~mcexp.experiment.result.Training`: no curve, no cost of
    a training, no updates; the rollouts simulated are its ``tested`` test rollouts."""
    return Training(
        final_cost=None,
        start_cost=None,
        best_cost=None,
        mean_final_cost=None,
        improvement=None,
        flat_curve=False,
        updates=0,
        converged=None,
        rollouts_simulated=tested,
        diverged_rollouts=0,
    )


def job_metrics(cfg, setup: Setup, state, objective, theta, rows, proxy_rows, info) -> Metrics:
    """The job's :class:`~mcexp.experiment.result.Metrics`; ``info``: the run's ``threads``,
    ``wall_s`` and ``config_digest``; ``state`` and ``objective`` None for an untrained
    method (optimiser ``none``, no exploration)."""
    trained, o = state is not None, cfg.optimizer
    name = optimizer_name(cfg) if trained else "none"
    tested = len(rows) + (len(proxy_rows) if proxy_rows is not None else 0)
    return Metrics(
        identity=Identity(
            study=cfg.study,
            task=cfg.task.name,
            method=cfg.method.name,
            optimizer=name,
            world=str(cfg.world.name),
            frame=str(cfg.uncertainty.frame),
            seed=cfg.seed,
            eval_seed=cfg.eval.seed,
        ),
        setting=Setting(
            chamfer_ratio=cfg.task.chamfer_ratio,
            mu=cfg.task.mu,
            mu_hole=cfg.task.mu_hole,
            eval_mu=cfg.task.mu if cfg.eval.mu is None else cfg.eval.mu,
            scenarios=setup.poses.shape[0],
            exploration_mm=o.sigma * 1e3 if trained else None,
            elitist=bool(name == "pibb" and o.elitist) if trained else None,
        ),
        evaluation=evaluation_metrics(rows, proxy_rows),
        training=_training(cfg, state, objective, theta, tested) if trained else _untrained(tested),
        run=Run(
            **info, finished_at=time.time(), versions=versions(_PACKAGES), git_commit=git_commit()
        ),
    )


CURVE = (
    "update",
    "simulated",
    *(f"mean_{name}" for name in COMPONENTS),
    "best_sample",
    "median_sample",
    "best_total",
    "diverged",
    "sigma",
)
"""The columns of ``curve.csv`` (:func:`mcexp.experiment.train.train`'s rows); an untrained
method's curve has them and no row."""


def write_results(cfg, setup: Setup, sim, state, objective, theta, tested, out, info) -> Metrics:
    """The job's :class:`~mcexp.experiment.jobfolder.JobResult` written into ``out``
    (``metrics.json`` last); ``tested``: :func:`evaluate_trained`'s ``(rows, proxy_rows,
    nominal, frames)``, ``info``: the run's ``threads``, ``wall_s`` and ``config_digest``;
    ``state`` and ``objective`` None for an untrained method.  Returns the metrics."""
    rows, proxy_rows, nominal, frames = tested
    metrics = job_metrics(cfg, setup, state, objective, theta, rows, proxy_rows, info)
    resolved = OmegaConf.to_container(cfg, resolve=True)
    resolved.pop("hydra", None)
    JobResult(
        config=resolved,
        policy=_policy(cfg, setup, sim, state, theta),
        curve=pd.DataFrame(state.curve) if state is not None else pd.DataFrame(columns=CURVE),
        trials=pd.DataFrame(rows),
        proxy_trials=None if proxy_rows is None else pd.DataFrame(proxy_rows),
        nominal=nominal,
        frames=frames,
        metrics=metrics,
    ).write(out)
    return metrics


def run_job(
    cfg: DictConfig, out: str | Path, *, parallel_jobs: int = 1, progress: bool | None = None
) -> Metrics:
    """Train and evaluate the policy of ``cfg`` into the folder ``out``; returns its metrics.

    :func:`build`, :func:`train_job` (an untrained method: :func:`untrained_setup`),
    :func:`evaluate_trained`, :func:`write_results`; a finished job made with the same config
    is skipped, an interrupted one resumes."""
    out = Path(out)
    params = validate(cfg)
    resolved = OmegaConf.to_container(cfg, resolve=True)
    resolved.pop("hydra", None)
    digest = _digest(resolved)
    if cfg.method.name == "ppo":
        from mcexp.experiment.rl import run_rl_job

        return run_rl_job(cfg, out, digest, parallel_jobs=parallel_jobs)
    done = _complete(out, digest)
    if done is not None:
        log.info("%s is complete: skipped", out)
        return done
    started = time.perf_counter()
    write_config(out, resolved)
    setup = build(cfg, params)
    threads = threads_for_job(cfg, parallel_jobs)
    with Simulator(setup.scene, nthread=threads) as sim:
        if cfg.method.name in UNTRAINED:
            state, objective, earlier = None, None, 0.0
            setup = untrained_setup(cfg, setup, sim)
            theta = np.zeros(setup.dmp.shape)
        else:
            state, objective, earlier = train_job(cfg, setup, sim, out, digest, started, progress)
            theta = state.best_theta.reshape(setup.dmp.shape)
        tested = evaluate_trained(cfg, setup, sim, theta, out, threads)
        info = {
            "threads": threads,
            "wall_s": earlier + time.perf_counter() - started,
            "config_digest": digest,
        }
        metrics = write_results(cfg, setup, sim, state, objective, theta, tested, out, info)
    log.info(
        "%s: %d/%d successes after %d updates",
        out,
        metrics.evaluation.success,
        metrics.evaluation.trials,
        metrics.training.updates,
    )
    return metrics
