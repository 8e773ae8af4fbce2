"""The job folder: its files, and the one module that names, writes, finds and reads them.

A finished job folder (written by :func:`mcexp.experiment.job.run_job` through
:meth:`JobResult.write`) holds:

- ``config.yaml`` (:data:`CONFIG`): the resolved config;
- ``policy.npz`` (:data:`POLICY`, :class:`~mcexp.experiment.result.Policy`): ``theta (K, P)``,
  ``u0 (K,)``, ``uT (K,)``, the DMP's ``n_dims``, ``n_basis``, ``duration``, ``dt``, ``alpha``,
  ``width``, the ``physics_timestep`` and the training ``scenario_poses (S, 3)``: enough to
  replay the controls without the config; and ``incumbents (updates, K·P)``, the policy after
  every update (a training stopped after ``k`` updates returns row ``k − 1``: what the
  convergence study tests); a method without DMP weights (the spiral search) keeps its set
  points ``controls (n, K)`` instead, with ``theta`` zeros and no incumbents; a training
  that started elsewhere than Θ = 0 (``method.start=spiral``) keeps its start ``start (K·P,)``;
- ``curve.csv`` (:data:`CURVE`): one row per update (every cost component of the mean policy,
  the best so far, the rollouts simulated); its columns and no row for an untrained method;
- ``trials.csv`` (:data:`TRIALS`): one row per test trial in the model's world (the hole's
  offset, success, failure reason, depth, tilt, cost, …), and ``trials_proxy.csv``
  (:data:`PROXY_TRIALS`) the same trials in the proxy world (with each trial's drawn physics)
  when the job ran with ``world=proxy``;
- ``nominal.npz`` (:data:`NOMINAL`): the policy's rollout at the estimated hole pose in its
  test world, ``time (n,)``, ``z (n, 3)``, ``controls (n, 2, 2)``, ``pivots (n, 2, 2)``,
  ``normal_force (n, 2)``, ``tangential_force (n, 2)``: what the force and path figures read;
- ``frames.npz`` (:data:`FRAMES`): the sim test trials at :data:`FPS` frames a second, for
  videos: ``state (B, F, nstate)`` (MuJoCo's full physics state, float32),
  ``controls (B, F, 2, 2)``, ``pivots (B, F, 2, 2)``, ``fixture (B, 3)`` and the physics
  ``steps (F,)`` they were taken at;
- ``metrics.json`` (:data:`METRICS`, :class:`~mcexp.experiment.result.Metrics`): written last,
  the mark of completion;
- while training, ``checkpoint.json``/``checkpoint.npz`` (:func:`save_training`).

Every file is written atomically (:mod:`mcexp.experiment.checkpoint`), JSON, CSV or NPZ.  Every
reader applies :func:`mcexp.experiment.result.upgrade`, so a folder of an older version reads
as the current one; what it lacks that only a simulation makes (``nominal.npz``,
``frames.npz``) ``mcexp upgrade`` adds (:func:`mcexp.experiment.upgrade.upgrade_folder`).
No other module opens a job's file by name (a test checks).

Every reader refuses a damaged file in one line that names it and what is wrong:
:class:`~mcexp.experiment.checkpoint.CheckpointError` where it cannot be read (absent, empty,
cut off, not JSON, YAML, CSV or NPZ; a CSV or YAML file must end its last line, so one cut
off within a line is told from a whole one), :class:`~mcexp.experiment.result.ResultError`
where it lacks what its readers need (a table's :data:`TRIAL_COLUMNS` or :data:`CURVE_COLUMNS`,
an NPZ file's arrays, a key of ``metrics.json``).  A command runs in :func:`refusing_damage`,
which turns either into ``<command>: error: <message>`` and exit status 2.  A file cut off at
the end of a line, or changed within, can read as a whole one: the folder keeps no checksums.
"""

from __future__ import annotations

import contextlib
import io
import re
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import yaml
from omegaconf import DictConfig, OmegaConf

from mcexp.core.dmp import DMP
from mcexp.core.spiral import SetPoints
from mcexp.experiment import checkpoint
from mcexp.experiment.result import Metrics, Policy, ResultError, upgrade

__all__ = [
    "CURVE_COLUMNS",
    "FPS",
    "TRIAL_COLUMNS",
    "JobResult",
    "find_jobs",
    "has_frames",
    "has_nominal",
    "has_proxy_trials",
    "hole_offsets",
    "load_policy",
    "load_training",
    "missing_results",
    "nominal_arrays",
    "read_config",
    "read_curve",
    "read_frames",
    "read_metrics",
    "read_nominal",
    "read_policy",
    "read_rl_policy",
    "read_trials",
    "refusing_damage",
    "save_training",
    "schema_version",
    "trial_frames",
    "write_config",
    "write_csv",
    "write_rl_job",
]

CONFIG = "config.yaml"
POLICY = "policy.npz"
CURVE = "curve.csv"
TRIALS = "trials.csv"
PROXY_TRIALS = "trials_proxy.csv"
NOMINAL = "nominal.npz"
FRAMES = "frames.npz"
METRICS = "metrics.json"
RL_POLICY = "rl_policy.npz"
CHECKPOINT = "checkpoint"
"""The stem of the training checkpoint, ``checkpoint.json`` and ``checkpoint.npz``."""
FPS = 25.0
"""Frames a second that ``frames.npz`` keeps (of the physics' 400 steps a second)."""
RESULT_FILES = (CONFIG, POLICY, CURVE, TRIALS, METRICS)
"""The files of every finished job folder (``trials_proxy.csv`` too with ``world=proxy``)."""
JOB_FILES = (
    *RESULT_FILES,
    PROXY_TRIALS,
    NOMINAL,
    FRAMES,
    f"{CHECKPOINT}.json",
    f"{CHECKPOINT}.npz",
)
"""Every file a job folder may hold."""
TRIAL_COLUMNS = ("trial", "success")
"""The columns every trials table (``trials.csv``, ``trials_proxy.csv``) has: what pairs two
jobs' trials and counts their successes."""
CURVE_COLUMNS = ("update", "mean_total")
"""The columns every learning curve has (a trained method's, PPO's and an untrained one's,
which has no row)."""
NOMINAL_ARRAYS = ("time", "z", "controls", "pivots", "normal_force", "tangential_force")
"""The arrays of ``nominal.npz`` (:func:`nominal_arrays`)."""
FRAME_ARRAYS = ("state", "controls", "pivots", "fixture", "steps")
"""The arrays of ``frames.npz`` (:func:`trial_frames`)."""
RL_ARRAYS = (
    *("obs_mean", "obs_var", "clip_obs", "obs_epsilon"),
    *("policy/action_net.weight", "policy/action_net.bias"),
)
"""The arrays every ``rl_policy.npz`` has (the normaliser and the action head; the hidden
layers vary with the network)."""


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


@contextlib.contextmanager
def refusing_damage(prog: str):
    """Run a command (``with`` it, or decorate its ``main``): a damaged job folder (a
    :class:`~mcexp.experiment.result.ResultError` or
    :class:`~mcexp.experiment.checkpoint.CheckpointError` from its readers) ends it with
    status 2 and one line on stderr, ``<prog>: error: <message>``, instead of a traceback."""
    try:
        yield
    except (ResultError, checkpoint.CheckpointError) as err:
        print(f"{prog}: error: {' '.join(str(err).split())}", file=sys.stderr)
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


def missing_results(job: str | Path) -> list[str]:
    """The files of every finished job folder (:data:`RESULT_FILES`) that ``job`` lacks."""
    return [name for name in RESULT_FILES if not (Path(job) / name).exists()]


# ---------------------------------------------------------------------------- reading


def _located(path: Path, err: ValueError) -> ResultError:
    """``err`` (whose message may start with the file's bare name) naming the file's path."""
    message = str(err).removeprefix(f"{path.name}:").strip()
    return ResultError(f"{path}: {message}")


def _lines(path: Path, kind: str) -> str:
    """The text of a line-based file (CSV, YAML), which the project writes with every line
    ended: one whose last line has no end was cut off."""
    text = checkpoint.read_text(path, kind)
    if not text.endswith("\n"):
        raise checkpoint.CheckpointError(
            f"cannot read {kind} file {path}: truncated (its last line has no end)"
        )
    return text


def _yaml_problem(err: Exception) -> str:
    """A YAML error in a few words: its problem and line (the file is named apart)."""
    mark = getattr(err, "problem_mark", None)
    if mark is None:
        return (str(err).splitlines() or [type(err).__name__])[0]
    return f"{getattr(err, 'problem', None) or err} at line {mark.line + 1}"


class _ConfigLoader(yaml.CSafeLoader if yaml.__with_libyaml__ else yaml.SafeLoader):
    """The safe YAML loader, in C where PyYAML has it (a report reads hundreds of configs:
    OmegaConf's pure-Python load took two thirds of reading a job folder), reading what
    OmegaConf reads: a float written without a point (``1e-3``) is a float, and a key
    written twice is an error."""

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key, _ in node.value:
            if key.value in seen:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key.value!r}", key.start_mark
                )
            seen.add(key.value)
        return super().construct_mapping(node, deep=deep)


_ConfigLoader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(r"^[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+$"),
    list("-+0123456789"),
)


def _load_config(path: Path) -> dict:
    text = _lines(path, "YAML")
    try:
        cfg = yaml.load(text, Loader=_ConfigLoader)
    except yaml.YAMLError as err:
        raise checkpoint.CheckpointError(
            f"cannot read YAML file {path}: truncated or corrupt ({_yaml_problem(err)})"
        ) from err
    if not isinstance(cfg, dict):
        raise ResultError(f"{path}: not a YAML mapping (a config is one)")
    if not cfg:
        raise ResultError(f"{path}: no setting (an empty mapping)")
    return cfg


def _read_csv(path: Path, columns: tuple[str, ...]) -> pd.DataFrame:
    """A job's table; CheckpointError where it cannot be read as CSV, ResultError where it
    lacks one of ``columns``."""
    text = _lines(path, "CSV")
    try:
        table = pd.read_csv(io.StringIO(text))
    except pd.errors.EmptyDataError as err:
        raise checkpoint.CheckpointError(f"cannot read CSV file {path}: no header") from err
    except (pd.errors.ParserError, ValueError) as err:
        problem = " ".join(str(err).split())
        raise checkpoint.CheckpointError(
            f"cannot read CSV file {path}: truncated or corrupt ({problem})"
        ) from err
    lacking = [c for c in columns if c not in table]
    if lacking:
        raise ResultError(f"{path}: no column {lacking[0]!r} (required: {', '.join(columns)})")
    return table


def _metrics_doc(job: Path) -> dict:
    doc = checkpoint.load_json(job / METRICS)
    if not isinstance(doc, dict):
        raise ResultError(f"{job / METRICS}: not a JSON object")
    return doc


def _metrics(job: Path, doc: dict) -> Metrics:
    try:
        return Metrics.from_json(doc)
    except ResultError as err:
        raise _located(job / METRICS, err) from err


def _contents(job: str | Path, *, config: bool = True) -> tuple[dict, dict, pd.DataFrame | None]:
    """``(metrics, config, curve)`` of a finished job folder, upgraded; the config (not read
    with ``config=False``) and the curve may be absent (a hand-made folder): ``{}`` and None."""
    job = Path(job)
    doc = _metrics_doc(job)
    cfg = _load_config(job / CONFIG) if config and (job / CONFIG).exists() else {}
    curve = _read_csv(job / CURVE, CURVE_COLUMNS) if (job / CURVE).exists() else None
    try:
        return upgrade(doc, cfg, curve)
    except ResultError as err:
        raise _located(job / METRICS, err) from err


def schema_version(job: str | Path) -> int:
    """The version of the format ``job`` was written in (0: before ``schema_version``)."""
    return int(_metrics_doc(Path(job)).get("schema_version", 0))


def read_metrics(job: str | Path) -> Metrics:
    """A job's ``metrics.json``, typed (an older folder's upgraded, from its curve)."""
    doc = _metrics_doc(Path(job))
    if "schema_version" not in doc:
        doc = _contents(job, config=False)[0]
    return _metrics(Path(job), doc)


def read_config(job: str | Path) -> DictConfig:
    """A finished job's ``config.yaml`` (an older folder's upgraded)."""
    job = Path(job)
    if not (job / CONFIG).exists():
        raise ResultError(f"{job}: no {CONFIG}: not a job folder")
    return OmegaConf.create(_contents(job)[1])


def read_curve(job: str | Path) -> pd.DataFrame:
    """A finished job's learning curve, one row per update (an older folder's upgraded)."""
    curve = _contents(job)[2]
    if curve is None:
        raise ResultError(f"{job}: no {CURVE}: not a job folder")
    return curve


def read_trials(job: str | Path, world: str = "sim") -> pd.DataFrame:
    """A job's test trials in ``world`` (``sim``: ``trials.csv``; ``proxy``:
    ``trials_proxy.csv``)."""
    if world not in ("sim", "proxy"):
        raise ValueError(f"world={world!r}: must be 'sim' or 'proxy'")
    path = Path(job) / (TRIALS if world == "sim" else PROXY_TRIALS)
    trials = _read_csv(path, TRIAL_COLUMNS)
    success = trials["success"]
    bad = ~(success.isin([True, False]) | success.astype(str).isin(["True", "False"]))
    if bad.any():
        row = int(bad.to_numpy().argmax())
        raise ResultError(
            f"{path}: column 'success' holds {success.iloc[row]!r} (row {row + 1}): "
            "True or False expected"
        )
    return trials


def has_proxy_trials(job: str | Path) -> bool:
    """Whether the job was tested in the proxy world too (``trials_proxy.csv``)."""
    return (Path(job) / PROXY_TRIALS).exists()


def read_policy(job: str | Path) -> Policy:
    """A job's ``policy.npz``."""
    path = Path(job) / POLICY
    try:
        return Policy.from_arrays(checkpoint.load_npz(path))
    except (ResultError, TypeError) as err:  # TypeError: a setting that is no scalar
        raise _located(path, err) from err


def _arrays(path: Path, names: tuple[str, ...]) -> dict[str, np.ndarray]:
    """An NPZ file's arrays; ResultError where it lacks one of ``names``."""
    arrays = checkpoint.load_npz(path)
    lacking = [name for name in names if name not in arrays]
    if lacking:
        raise ResultError(f"{path}: no array {lacking[0]!r}")
    return arrays


def load_policy(job: str | Path) -> tuple[DMP | SetPoints, np.ndarray, np.ndarray, np.ndarray]:
    """``(dmp, theta, u0, uT)`` of a job's policy: enough to replay the controls (a set-point
    policy's ``dmp`` is its :class:`~mcexp.core.spiral.SetPoints`, ``theta`` zeros)."""
    policy = read_policy(job)
    return policy.dmp(), policy.theta, policy.u0, policy.uT


def has_nominal(job: str | Path) -> bool:
    """Whether the job folder holds its nominal rollout (every folder since it was added)."""
    return (Path(job) / NOMINAL).exists()


def has_frames(job: str | Path) -> bool:
    """Whether the job folder holds its test trials' frames (every folder since they were
    added)."""
    return (Path(job) / FRAMES).exists()


def _older(job: Path, name: str) -> ResultError:
    return ResultError(
        f"{job}: no {name} (a folder from before jobs saved it): add it with `mcexp upgrade {job}`"
    )


def read_nominal(job: str | Path) -> dict[str, np.ndarray]:
    """A job's rollout at the estimated hole pose (:data:`NOMINAL`); ResultError naming
    ``mcexp upgrade`` for a folder written before it existed."""
    job = Path(job)
    if not has_nominal(job):
        raise _older(job, NOMINAL)
    return _arrays(job / NOMINAL, NOMINAL_ARRAYS)


def read_frames(job: str | Path) -> dict[str, np.ndarray]:
    """A job's test-trial frames (:data:`FRAMES`); ResultError naming ``mcexp upgrade`` for a
    folder written before them."""
    job = Path(job)
    if not has_frames(job):
        raise _older(job, FRAMES)
    return _arrays(job / FRAMES, FRAME_ARRAYS)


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


# ---------------------------------------------------------------------------- writing


def write_config(job: str | Path, resolved: dict) -> None:
    """The job's resolved config as ``config.yaml`` (written before it trains)."""
    checkpoint.atomic_write_bytes(Path(job) / CONFIG, OmegaConf.to_yaml(resolved).encode())


def save_training(job: str | Path, optimizer, rng: np.random.Generator, extra: dict) -> None:
    """The training's checkpoint (``checkpoint.json``/``.npz``: the optimiser, its generator
    and ``extra``, JSON-able)."""
    checkpoint.save_optimizer(Path(job) / CHECKPOINT, optimizer, rng, extra)


def load_training(job: str | Path):
    """``(optimizer, rng, extra)`` of the job's training checkpoint, or None where it has
    none; CheckpointError where it is corrupt."""
    stem = Path(job) / CHECKPOINT
    if not stem.with_suffix(".json").exists():
        return None
    return checkpoint.load_optimizer(stem)


@dataclass(kw_only=True, eq=False)
class JobResult:
    """Everything a finished job folder holds but its checkpoint: the resolved ``config``
    (a mapping), the :class:`~mcexp.experiment.result.Policy`, the learning ``curve`` and the
    test ``trials`` (and ``proxy_trials`` with ``world=proxy``), the ``nominal`` rollout and
    the trials' ``frames`` (arrays; None in a folder from before them), and the
    :class:`~mcexp.experiment.result.Metrics`."""

    config: dict
    policy: Policy
    curve: pd.DataFrame
    trials: pd.DataFrame
    metrics: Metrics
    proxy_trials: pd.DataFrame | None = None
    nominal: dict[str, np.ndarray] | None = None
    frames: dict[str, np.ndarray] | None = None

    def write(self, folder: str | Path) -> None:
        """Every file into ``folder``, atomically, ``metrics.json`` last (the mark of
        completion)."""
        folder = Path(folder)
        write_config(folder, self.config)
        checkpoint.save_npz(folder / POLICY, self.policy.to_arrays())
        if self.nominal is not None:
            checkpoint.save_npz(folder / NOMINAL, self.nominal)
        if self.frames is not None:
            checkpoint.save_npz(folder / FRAMES, self.frames)
        write_csv(folder / CURVE, self.curve)
        write_csv(folder / TRIALS, self.trials)
        if self.proxy_trials is not None:
            write_csv(folder / PROXY_TRIALS, self.proxy_trials)
        checkpoint.save_json(folder / METRICS, self.metrics.to_json())

    @classmethod
    def read(cls, folder: str | Path) -> JobResult:
        """A finished job folder (an older one upgraded); CheckpointError or ResultError
        where a file is missing or corrupt."""
        folder = Path(folder)
        doc, config, curve = _contents(folder)
        metrics = _metrics(folder, doc)
        if curve is None or not config:
            raise ResultError(f"{folder}: no {CURVE if curve is None else CONFIG}")
        proxy = metrics.identity.world == "proxy"
        return cls(
            config=config,
            policy=read_policy(folder),
            curve=curve,
            trials=read_trials(folder),
            metrics=metrics,
            proxy_trials=read_trials(folder, "proxy") if proxy else None,
            nominal=read_nominal(folder) if has_nominal(folder) else None,
            frames=read_frames(folder) if has_frames(folder) else None,
        )


def write_rl_job(
    folder: str | Path,
    *,
    config: dict,
    weights: dict[str, np.ndarray],
    curve: pd.DataFrame,
    trials: pd.DataFrame,
    metrics: Metrics,
    proxy_trials: pd.DataFrame | None = None,
) -> None:
    """A reinforcement-learning job's folder (:mod:`mcexp.experiment.rl`): what
    :meth:`JobResult.write` writes but the DMP's ``policy.npz``, the nominal rollout and the
    frames, and the network's ``weights`` in ``rl_policy.npz`` (:data:`RL_POLICY`);
    ``metrics.json`` last."""
    folder = Path(folder)
    write_config(folder, config)
    checkpoint.save_npz(folder / RL_POLICY, weights)
    write_csv(folder / CURVE, curve)
    write_csv(folder / TRIALS, trials)
    if proxy_trials is not None:
        write_csv(folder / PROXY_TRIALS, proxy_trials)
    checkpoint.save_json(folder / METRICS, metrics.to_json())


def read_rl_policy(job: str | Path) -> dict[str, np.ndarray]:
    """A reinforcement-learning job's network weights and observation statistics."""
    return _arrays(Path(job) / RL_POLICY, RL_ARRAYS)
