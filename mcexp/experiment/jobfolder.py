"""The job folder: its files, and the one place that writes, finds and reads them.

A finished job folder (written by :func:`mcexp.experiment.job.run_job`) holds:

- ``config.yaml``: the resolved config;
- ``policy.npz``: ``theta (K, P)``, ``u0 (K,)``, ``uT (K,)``, the DMP's ``n_dims``, ``n_basis``,
  ``duration``, ``dt``, ``alpha``, ``width``, the ``physics_timestep`` and the training
  ``scenario_poses (S, 3)``: enough to replay the controls without the config; and
  ``incumbents (updates, K·P)``, the policy after every update (a training stopped after
  ``k`` updates returns row ``k − 1``: what the convergence study tests);
- ``curve.csv``: one row per update (every cost component of the mean policy, the best so far);
- ``trials.csv``: one row per test trial in the model's world (the hole's offset, success,
  failure reason, depth, tilt, cost, …), and ``trials_proxy.csv`` the same trials in the proxy
  world (with each trial's drawn physics) when the job ran with ``world=proxy``;
- ``nominal.npz``: the policy's rollout at the estimated hole pose in its test world,
  ``time (n,)``, ``z (n, 3)``, ``controls (n, 2, 2)``, ``pivots (n, 2, 2)``,
  ``normal_force (n, 2)``, ``tangential_force (n, 2)``: what the force and path figures
  read (folders written before it existed lack it; :func:`mcexp.experiment.replay.nominal`
  re-simulates those);
- ``frames.npz``: the sim test trials at :data:`FPS` frames a second, for videos:
  ``state (B, F, nstate)`` (MuJoCo's full physics state, float32), ``controls (B, F, 2, 2)``,
  ``pivots (B, F, 2, 2)``, ``fixture (B, 3)`` and the physics ``steps (F,)`` they were taken at;
- ``metrics.json``: written last, the mark of completion;
- while training, ``checkpoint.json``/``checkpoint.npz``.

Every file is written atomically (:mod:`mcexp.experiment.checkpoint`), JSON, CSV or NPZ.
"""

from __future__ import annotations

import io
import sys
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from mcexp.core.dmp import DMP
from mcexp.experiment import checkpoint

__all__ = [
    "FPS",
    "FRAMES",
    "METRICS",
    "NOMINAL",
    "RESULT_FILES",
    "find_jobs",
    "hole_offsets",
    "load_policy",
    "nominal_arrays",
    "read_frames",
    "read_metrics",
    "read_nominal",
    "read_trials",
    "trial_frames",
    "write_csv",
]

METRICS = "metrics.json"
NOMINAL = "nominal.npz"
FRAMES = "frames.npz"
FPS = 25.0
"""Frames a second that ``frames.npz`` keeps (of the physics' 400 steps a second)."""
RESULT_FILES = ("config.yaml", "policy.npz", "curve.csv", "trials.csv", METRICS)
"""The files of every finished job folder (``trials_proxy.csv`` too with ``world=proxy``)."""


def unwritable(folder: str | Path) -> str | None:
    """Why nothing could be written to ``folder`` (which need not exist yet), or None: a file
    must be creatable in the deepest existing folder on the way to it.  Nothing is left."""
    folder = Path(folder).absolute()
    existing = next(p for p in (folder, *folder.parents) if p.exists())
    try:
        if not existing.is_dir():
            raise NotADirectoryError(20, "not a folder")
        with tempfile.TemporaryFile(dir=existing):
            pass
    except OSError as err:
        return f"cannot write in {existing} ({err.strerror or err})"
    return None


def check_out(prog: str, out: str | Path | None) -> None:
    """A command's ``--out`` check, before any work: exit with status 2 and one line naming
    the folder and why it cannot be written."""
    why = None if out is None else unwritable(out)
    if why:
        print(f"{prog}: error: --out {out}: {why}", file=sys.stderr)
        sys.exit(2)


def find_jobs(paths) -> list[Path]:
    """Finished job folders (holding ``metrics.json``) at or below each path, sorted."""
    jobs: set[Path] = set()
    for path in map(Path, paths):
        if (path / METRICS).exists():
            jobs.add(path)
        jobs.update(p.parent for p in path.glob(f"**/{METRICS}"))
    return sorted(jobs)


def write_csv(path: str | Path, table: pd.DataFrame | list[dict], **to_csv) -> None:
    """Write a table (a DataFrame or rows) as CSV, atomically; ``to_csv``: pandas options."""
    df = table if isinstance(table, pd.DataFrame) else pd.DataFrame(table)
    buf = io.StringIO()
    df.to_csv(buf, index=False, **to_csv)
    checkpoint.atomic_write_bytes(Path(path), buf.getvalue().encode())


def hole_offsets(trials: pd.DataFrame) -> np.ndarray:
    """The trials' hole poses ``(n, 3)`` (m, m, rad) relative to the estimate, from a trials
    table's ``dx_mm``, ``dy_mm``, ``dtheta_deg``."""
    return np.column_stack(
        [trials["dx_mm"] / 1e3, trials["dy_mm"] / 1e3, np.deg2rad(trials["dtheta_deg"])]
    )


def read_metrics(job: str | Path) -> dict:
    """A job's ``metrics.json``."""
    return checkpoint.load_json(Path(job) / METRICS)


def read_trials(job: str | Path, world: str = "sim") -> pd.DataFrame:
    """A job's test trials in ``world`` (``sim``: ``trials.csv``; ``proxy``:
    ``trials_proxy.csv``)."""
    name = "trials.csv" if world == "sim" else f"trials_{world}.csv"
    return pd.read_csv(Path(job) / name)


def load_policy(path: str | Path) -> tuple[DMP, np.ndarray, np.ndarray, np.ndarray]:
    """``(dmp, theta, u0, uT)`` from a job's ``policy.npz`` (or the job folder): enough to
    replay the controls."""
    path = Path(path)
    data = checkpoint.load_npz(path / "policy.npz" if path.is_dir() else path)
    dmp = DMP(
        int(data["n_dims"]),
        int(data["n_basis"]),
        float(data["duration"]),
        float(data["dt"]),
        alpha=float(data["alpha"]),
        width=float(data["width"]),
    )
    return dmp, data["theta"], data["u0"], data["uT"]


def read_nominal(job: str | Path) -> dict[str, np.ndarray] | None:
    """A job's rollout at the estimated hole pose (:data:`NOMINAL`), or None for a folder
    written before it existed (:func:`mcexp.experiment.replay.nominal` re-simulates those)."""
    job = Path(job)
    if not (job / NOMINAL).exists():
        return None
    return checkpoint.load_npz(job / NOMINAL)


def nominal_arrays(traj) -> dict[str, np.ndarray]:
    """What :data:`NOMINAL` holds, from the first rollout of a :class:`~mcexp.sim.rollout.
    Trajectories`."""
    return {
        "time": traj.time,
        "z": traj.z[0],
        "controls": traj.controls[0],
        "pivots": traj.pivots[0],
        "normal_force": traj.normal_force[0],
        "tangential_force": traj.tangential_force[0],
    }


def trial_frames(traj, fps: float = FPS) -> dict[str, np.ndarray]:
    """What :data:`FRAMES` holds, from a batch of :class:`~mcexp.sim.rollout.Trajectories`:
    every ``1/fps`` s of each rollout, and its last step."""
    n = traj.state.shape[1]
    dt = float(traj.time[1] - traj.time[0]) if n > 1 else 1.0
    stride = max(1, round(1.0 / (fps * dt)))
    steps = np.unique(np.r_[np.arange(0, n, stride), n - 1])
    return {
        "state": traj.state[:, steps].astype(np.float32),
        "controls": traj.controls[:, steps],
        "pivots": traj.pivots[:, steps],
        "fixture": traj.fixture,
        "steps": steps,
    }


def read_frames(job: str | Path) -> dict[str, np.ndarray] | None:
    """A job's test-trial frames (:data:`FRAMES`), or None for a folder written before it."""
    job = Path(job)
    return checkpoint.load_npz(job / FRAMES) if (job / FRAMES).exists() else None
