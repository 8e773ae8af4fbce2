"""Job folders of every method for the baselines' tests: one real tiny job (the app's
``run_job``), and folders derived from it by hand (another method, seed, row, outcomes,
budget, learning curve), written through :class:`~mcexp.experiment.jobfolder.JobResult` as
every job writes them."""

import copy
import dataclasses
from pathlib import Path

import numpy as np
import pandas as pd
from conftest import TINY
from hydra import compose, initialize_config_dir

from mcexp.experiment.app import CONF_DIR
from mcexp.experiment.job import run_job
from mcexp.experiment.jobfolder import JobResult
from mcexp.experiment.result import Metrics

N_TRIALS = 20


def tiny_job(folder: Path, overrides=()) -> Path:
    """A real pih job at :data:`conftest.TINY` size (a few seconds) in ``folder``."""
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        cfg = compose("config", overrides=["+task=pih", *TINY, *overrides])
    run_job(cfg, folder)
    return folder


def trials_table(success, dx_shift: dict | None = None) -> pd.DataFrame:
    """A trials table of the outcomes ``success``, the hole offsets the same for every job
    (trial ``i`` moved by ``dx_shift[i]`` mm)."""
    n = len(success)
    dx = np.linspace(-30.0, 30.0, n)
    for i, shift in (dx_shift or {}).items():
        dx[i] += shift
    return pd.DataFrame(
        {
            "trial": np.arange(n),
            "dx_mm": dx,
            "dy_mm": np.linspace(-0.5, 0.5, n),
            "dtheta_deg": np.linspace(-4.0, 4.0, n),
            "success": np.asarray(success, dtype=bool),
            "reason": np.where(success, "success", "misaligned"),
        }
    )


def derive(
    source: JobResult,
    folder: Path,
    *,
    method: str,
    seed: int,
    success=None,
    task: str = "pih",
    ratio: float = 0.385,
    optimizer: str | None = None,
    budget: float | None = None,
    world: str | None = None,
    rollouts: int | None = None,
    wall_s: float | None = None,
    dx_shift: dict | None = None,
    curve: pd.DataFrame | None = None,
    frames: dict | None = None,
) -> Path:
    """A job folder like ``source`` but of ``method`` and ``seed`` on the row ``(task,
    ratio)``, tested with the outcomes ``success`` (:func:`trials_table`)."""
    config = copy.deepcopy(source.config)
    config["method"]["name"], config["seed"] = method, seed
    config["task"]["name"], config["task"]["chamfer_ratio"] = task, ratio
    if budget is not None:
        config.setdefault("rl", {})["budget"] = budget
    if world is not None:
        config.setdefault("world", {})["name"] = world
    trials = source.trials if success is None else trials_table(success, dx_shift)
    m = source.metrics
    metrics = Metrics(
        identity=dataclasses.replace(
            m.identity,
            method=method,
            seed=seed,
            task=task,
            optimizer=optimizer or m.identity.optimizer,
        ),
        setting=dataclasses.replace(m.setting, chamfer_ratio=ratio),
        evaluation=dataclasses.replace(
            m.evaluation, success=int(trials["success"].sum()), trials=len(trials)
        ),
        training=dataclasses.replace(
            m.training,
            rollouts_simulated=m.training.rollouts_simulated if rollouts is None else rollouts,
        ),
        run=dataclasses.replace(m.run, wall_s=m.run.wall_s if wall_s is None else wall_s),
    )
    JobResult(
        config=config,
        policy=source.policy,
        curve=source.curve if curve is None else curve,
        trials=trials,
        metrics=metrics,
        frames=frames,
    ).write(folder)
    return folder


def outcomes(k: int, n: int = N_TRIALS, first: int = 0) -> np.ndarray:
    """``n`` booleans with ``k`` successes starting at trial ``first`` (cyclically)."""
    ok = np.zeros(n, dtype=bool)
    ok[(first + np.arange(k)) % n] = True
    return ok
