"""What a finished job is, typed: its :class:`Metrics` (``metrics.json``), its :class:`Policy`
(``policy.npz``), and :func:`upgrade`, which brings the contents of a folder written by an
older version of the project to :data:`SCHEMA_VERSION`.

Nothing here opens a file: :mod:`mcexp.experiment.jobfolder` reads and writes them.

``metrics.json`` is one flat JSON object (sorted keys, two-space indent); each group below
owns some of its keys, and a key's name on disk is the field's name:

- :class:`Identity`: which job it is (study, task, method, optimiser, test world, pose-error
  frame, training and test seeds): what tables group and pair by;
- :class:`Setting`: the scene and search it ran with (chamfer ratio, frictions, scenarios,
  exploration);
- :class:`Evaluation`: the policy on its held-out test trials;
- :class:`Training`: the learning curve's summary and the rollouts spent;
- :class:`Run`: where and when it ran (volatile: threads, wall time, finish time) and with
  what (config digest, package versions, commit);

and ``schema_version`` (:data:`SCHEMA_VERSION`; folders written before it existed lack it).
"""

from __future__ import annotations

import dataclasses
import types
import typing
from dataclasses import dataclass

import numpy as np
import pandas as pd

from mcexp.core.dmp import DMP
from mcexp.core.spiral import SetPoints
from mcexp.experiment.train import FLAT, improvement

__all__ = [
    "GROUPS",
    "LEGACY_FRAME",
    "SCHEMA_VERSION",
    "VALIDATION_TRIALS",
    "Evaluation",
    "Identity",
    "Metrics",
    "Policy",
    "ResultError",
    "Run",
    "Setting",
    "Training",
    "upgrade",
]

VALIDATION_TRIALS = 20
"""How many validation poses a learning curve's point is measured on
(:func:`mcexp.experiment.evaluate.validation_poses`; a curve's ``validation_success`` is the
share of them a policy inserts)."""

SCHEMA_VERSION = 1
"""The version of the job folder's format this code writes (``metrics.json``'s
``schema_version``).  0: any folder from before the key existed, whose keys varied."""
LEGACY_FRAME = "entrance"
"""The pose-error frame of job folders written before ``metrics.json`` recorded one."""


class ResultError(ValueError):
    """A job folder's contents do not fit its schema: the message names the key and what is
    accepted, in one line."""


@dataclass(frozen=True, kw_only=True)
class Identity:
    """Which job it is.  ``None`` where an older folder never recorded the key."""

    study: str
    task: str
    method: str
    optimizer: str | None
    world: str
    frame: str
    seed: int
    eval_seed: int | None


@dataclass(frozen=True, kw_only=True)
class Setting:
    """The scene and the search the job ran with: ``chamfer_ratio``, the pad–object ``mu``
    and its test value ``eval_mu``, ``mu_hole``, the training scenarios ``scenarios`` (S), the
    exploration ``exploration_mm`` and whether PI-BB was ``elitist``."""

    chamfer_ratio: float | None
    mu: float | None
    mu_hole: float | None
    eval_mu: float | None
    scenarios: int | None
    exploration_mm: float | None
    elitist: bool | None


@dataclass(frozen=True, kw_only=True)
class Evaluation:
    """The policy on its held-out test trials: ``success`` of ``trials``, the failures by
    ``reasons``, the successes in the proxy world (``success_proxy``, None without
    ``world=proxy``) and of the untrained straight insertion (``success_straight``), the
    median tilt on entering the bore (None where no trial entered), the fraction of trials
    whose controls crossed, the largest rotation and the mean squeeze."""

    success: int
    trials: int
    reasons: dict[str, int] | None
    success_proxy: int | None
    success_straight: int | None
    median_entry_tilt_deg: float | None
    crossed_fraction: float | None
    max_rotation_deg: float | None
    mean_squeeze_N: float | None


@dataclass(frozen=True, kw_only=True)
class Training:
    """The learning curve's summary: the incumbent's cost per component (``final_cost``,
    ``total`` among them), the mean policy's cost at the start and the end, the incumbent's
    ``best_cost`` and its ``improvement`` on the start (``flat_curve`` below
    :data:`mcexp.experiment.train.FLAT`), the updates run, whether the stopping rule ended it,
    and the rollouts simulated and diverged."""

    final_cost: dict[str, float] | None
    start_cost: float | None
    best_cost: float | None
    mean_final_cost: float | None
    improvement: float | None
    flat_curve: bool
    updates: int | None
    converged: bool | None
    rollouts_simulated: int | None
    diverged_rollouts: int | None


@dataclass(frozen=True, kw_only=True)
class Run:
    """Where, when and with what the job ran: MuJoCo ``threads``, the wall time over every
    run of it (``wall_s``, resumed runs included), ``finished_at`` (Unix time), the digest of
    its resolved config, the package versions and the git commit."""

    threads: int | None
    wall_s: float | None
    config_digest: str | None
    finished_at: float | None
    versions: dict[str, str | None] | None
    git_commit: str | None


GROUPS = {
    "identity": Identity,
    "setting": Setting,
    "evaluation": Evaluation,
    "training": Training,
    "run": Run,
}
"""The groups of :class:`Metrics`, by attribute name."""


def _hints(cls) -> dict[str, object]:
    return typing.get_type_hints(cls)


def _accepts(hint, value) -> bool:
    """Whether ``value`` (decoded JSON) fits the annotation ``hint``."""
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return any(_accepts(h, value) for h in typing.get_args(hint))
    if hint is type(None):
        return value is None
    if typing.get_origin(hint) is dict:
        return isinstance(value, dict)
    if hint is float:
        return isinstance(value, int | float) and not isinstance(value, bool)
    if hint is int:
        return isinstance(value, int | np.integer) and not isinstance(value, bool)
    if hint is bool:
        return isinstance(value, bool | np.bool_)
    return isinstance(value, hint)


def _group(cls, doc: dict):
    hints = _hints(cls)
    values = {}
    for f in dataclasses.fields(cls):
        if f.name not in doc:
            raise ResultError(f"metrics.json: no key {f.name!r} ({cls.__name__})")
        value = doc[f.name]
        if not _accepts(hints[f.name], value):
            raise ResultError(f"metrics.json: {f.name}={value!r}: must be {_shown(hints[f.name])}")
        values[f.name] = value
    return cls(**values)


def _shown(hint) -> str:
    return str(hint).replace("typing.", "").replace("<class '", "").replace("'>", "")


@dataclass(frozen=True, kw_only=True)
class Metrics:
    """A job's ``metrics.json``, typed and grouped; :meth:`to_json` is the file's object
    (the same keys as before the groups existed, and ``schema_version``)."""

    identity: Identity
    setting: Setting
    evaluation: Evaluation
    training: Training
    run: Run
    schema_version: int = SCHEMA_VERSION

    def to_json(self) -> dict:
        """The flat JSON object of ``metrics.json``."""
        doc: dict = {}
        for name in GROUPS:
            doc.update(dataclasses.asdict(getattr(self, name)))
        doc["schema_version"] = self.schema_version
        return doc

    @classmethod
    def from_json(cls, doc: dict) -> Metrics:
        """The metrics of a ``metrics.json`` object at :data:`SCHEMA_VERSION` (see
        :func:`upgrade` for older ones); ResultError names a missing or mistyped key."""
        version = doc.get("schema_version")
        if version != SCHEMA_VERSION:
            raise ResultError(
                f"metrics.json: schema_version={version!r}: must be {SCHEMA_VERSION} "
                "(upgrade an older folder's metrics first; a newer one needs a newer mcexp)"
            )
        groups = {name: _group(group, doc) for name, group in GROUPS.items()}
        return cls(**groups, schema_version=version)


@dataclass(frozen=True, kw_only=True, eq=False)
class Policy:
    """A job's ``policy.npz``: the DMP weights ``theta (K, P)``, the start ``u0 (K,)`` and
    goal ``uT (K,)`` of the controls, the DMP's settings (``n_dims``, ``n_basis``,
    ``duration``, ``dt``, ``alpha``, ``width``), the physics timestep, the training
    ``scenario_poses (S, 3)`` and ``incumbents (updates, K·P)``, the policy after every
    update (None: a folder from before jobs kept them, or an untrained method's), and
    ``controls (duration/dt + 1, K)``, the set points of a method that has no DMP weights
    (the spiral search; its ``theta`` is zeros), None for a DMP's (and in older folders), and
    ``start (K·P,)``, the weights the training started from (``method.start``; None: Θ = 0,
    the straight insertion, and an untrained method's)."""

    theta: np.ndarray
    u0: np.ndarray
    uT: np.ndarray
    n_dims: int
    n_basis: int
    duration: float
    dt: float
    alpha: float
    width: float
    physics_timestep: float | None = None
    scenario_poses: np.ndarray | None = None
    incumbents: np.ndarray | None = None
    controls: np.ndarray | None = None
    start: np.ndarray | None = None

    ORDER = (
        "theta",
        "u0",
        "uT",
        "dt",
        "duration",
        "n_basis",
        "n_dims",
        "alpha",
        "width",
        "physics_timestep",
        "scenario_poses",
        "incumbents",
        "controls",
        "start",
    )
    """The arrays of ``policy.npz``, in the order they are written."""

    def dmp(self) -> DMP | SetPoints:
        """The DMP that turns ``theta`` into controls; for stored ``controls``, the
        :class:`~mcexp.core.spiral.SetPoints` that give them for any ``theta``."""
        if self.controls is not None:
            return SetPoints(self.controls, self.dt, self.n_basis)
        return DMP(
            self.n_dims,
            self.n_basis,
            self.duration,
            self.dt,
            alpha=self.alpha,
            width=self.width,
        )

    def to_arrays(self) -> dict[str, np.ndarray]:
        """The NPZ file's arrays (absent optional ones left out)."""
        return {k: getattr(self, k) for k in self.ORDER if getattr(self, k) is not None}

    @classmethod
    def from_arrays(cls, arrays: dict[str, np.ndarray]) -> Policy:
        """The policy of ``policy.npz``'s arrays; ResultError names a missing one."""
        scalars = {"n_dims": int, "n_basis": int, "duration": float, "dt": float}
        scalars |= {"alpha": float, "width": float}
        missing = [k for k in ("theta", "u0", "uT", *scalars) if k not in arrays]
        if missing:
            raise ResultError(f"policy.npz: no array {missing[0]!r}")
        optional = ("scenario_poses", "incumbents", "controls", "start")
        values = {k: arrays.get(k) for k in ("theta", "u0", "uT", *optional)}
        values |= {k: kind(arrays[k]) for k, kind in scalars.items()}
        if "physics_timestep" in arrays:
            values["physics_timestep"] = float(arrays["physics_timestep"])
        return cls(**{k: v for k, v in values.items() if v is not None})


def upgrade(
    metrics: dict, config: dict | None = None, curve: pd.DataFrame | None = None
) -> tuple[dict, dict, pd.DataFrame | None]:
    """The contents of a job folder of any earlier version at :data:`SCHEMA_VERSION`:
    ``(metrics, config, curve)`` from ``metrics.json``'s object, ``config.yaml``'s mapping and
    ``curve.csv`` (either may be absent); the inputs are not changed.

    Every compatibility rule for older folders is here:

    - ``metrics.json`` without ``schema_version``: ``study`` is ``table1``, ``frame``
      :data:`LEGACY_FRAME`, ``eval_mu`` the training ``mu``, ``seed`` 0, ``world`` ``sim``;
      ``improvement`` and ``flat_curve`` come from the curve (no curve: None and not flat);
      any other key it lacks is None.  It must name its ``task`` and ``method`` and count
      its ``success`` of ``trials``;
    - ``config.yaml``: ``eval.mu`` None where it lacks it, ``world.name`` ``sim`` where it
      has no world, ``uncertainty.frame`` the metrics' frame where it lacks it, and
      ``rl.hold`` 1 (every action for one ``policy.dt``) where it lacks it;
    - ``curve.csv``: ``best_total`` the best mean policy so far where it lacks it, and
      ``simulated`` (each update's rollouts) ``(popsize + 1) · S`` where it lacks it.

    What only a simulation can add (``nominal.npz``, ``frames.npz``) is
    :func:`mcexp.experiment.upgrade.upgrade_folder`'s (``mcexp upgrade``)."""
    if curve is not None:
        curve = _upgraded_curve(curve, metrics, config or {})
    if "schema_version" not in metrics:
        metrics = _upgraded_metrics(metrics, curve)
    elif metrics["schema_version"] != SCHEMA_VERSION:
        raise ResultError(
            f"metrics.json: schema_version={metrics['schema_version']!r}: this mcexp reads "
            f"at most {SCHEMA_VERSION}; install a newer one"
        )
    return metrics, _upgraded_config(config or {}, metrics), curve


def _upgraded_metrics(doc: dict, curve: pd.DataFrame | None) -> dict:
    lacking = [k for k in ("task", "method", "success", "trials") if k not in doc]
    if lacking:
        raise ResultError(f"metrics.json: no key {lacking[0]!r}: not a job's metrics")
    known = {
        "study": "table1",
        "frame": LEGACY_FRAME,
        "eval_mu": doc.get("mu"),
        "seed": 0,
        "world": "sim",
    }
    if "flat_curve" not in doc:
        gain = None if curve is None else improvement(curve.to_dict("records"))
        known["improvement"] = gain
        known["flat_curve"] = gain is not None and bool(gain < FLAT)
    keys = [f.name for group in GROUPS.values() for f in dataclasses.fields(group)]
    out = {k: doc.get(k, known.get(k)) for k in keys}
    out["schema_version"] = SCHEMA_VERSION
    return out


def _upgraded_curve(curve: pd.DataFrame, metrics: dict, config: dict) -> pd.DataFrame:
    curve = curve.copy()
    if "best_total" not in curve and "mean_total" in curve:
        curve["best_total"] = curve["mean_total"].cummin()
    popsize = config.get("optimizer", {}).get("popsize")
    scenarios = metrics.get("scenarios")
    if popsize is not None and scenarios is not None and "update" in curve:
        per_update = (int(popsize) + 1) * int(scenarios)
        if "simulated" not in curve:
            curve["simulated"] = per_update
        elif curve["simulated"].isna().any():  # a run resumed from an older checkpoint
            curve["simulated"] = curve["simulated"].fillna(per_update).astype(int)
    return curve


def _upgraded_config(config: dict, metrics: dict) -> dict:
    config = {k: dict(v) if isinstance(v, dict) else v for k, v in config.items()}
    if isinstance(config.get("eval"), dict):
        config["eval"].setdefault("mu", None)
    if config and "world" not in config:
        config["world"] = {"name": "sim"}
    if isinstance(config.get("uncertainty"), dict):
        config["uncertainty"].setdefault("frame", metrics.get("frame") or LEGACY_FRAME)
    if isinstance(config.get("rl"), dict):
        config["rl"].setdefault("hold", 1)
    return config
