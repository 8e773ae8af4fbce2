"""Structured config schemas (Hydra's ConfigStore) and the checks a config passes before any
simulation.

Groups and their public keys (documented contract): ``task`` (the scene: ``task.name``,
``task.chamfer_ratio``, ``task.mu`` pad–object friction, ``task.mu_hole`` … every geometric
field of :class:`~mcexp.sim.scene.SceneParams`), ``physics`` (``k_c``, damping, timestep …),
``method`` (``method.name`` base, robust or robust_dr, ``method.scenarios`` = S), ``optimizer``
(``_target_`` the class, ``optimizer.popsize`` = R, ``optimizer.sigma`` and the class's own
options), ``budget`` (``budget.updates``, ``budget.tol``, ``budget.patience``,
``budget.shrunk``), ``policy`` (DMP basis count, duration, dt), ``cost`` (α1…α5, ``d0``,
``l0``, ``k_t``, ``k_r``), ``uncertainty``
(``uncertainty.sigma_xy`` in m, ``uncertainty.sigma_theta_deg``, ``uncertainty.frame`` and
``uncertainty.pivot_depth``: :mod:`mcexp.core.uncertainty`), ``eval`` (``eval.trials``,
``eval.seed``, success thresholds), ``world`` (the test world: ``world.name`` sim or proxy and
the proxy's ranges, :mod:`mcexp.core.world`), and the top-level ``seed``.
"""

from __future__ import annotations

import dataclasses
import math
import os
import typing
from dataclasses import dataclass, field
from typing import Any

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf

from mcexp.core.costs import CostParams
from mcexp.core.uncertainty import PoseUncertainty, UncertaintyError
from mcexp.core.world import WorldError, WorldRanges
from mcexp.sim.params import SceneParamError, SceneParams
from mcexp.sim.success import SuccessCriteria

__all__ = [
    "Config",
    "ConfigError",
    "cost_params",
    "criteria",
    "optimizer_name",
    "pose_uncertainty",
    "register",
    "scene_params",
    "validate",
    "world_ranges",
]

PHYSICS_FIELDS = ("kc", "damping", "gravity", "timestep", "contact_timeconst", "settle_time")


class ConfigError(ValueError):
    """A config value is out of range: the message names the key, the value and what is
    accepted, in one line."""


def _task_schema():
    """``TaskConfig``: a name plus every non-physics field of SceneParams, with its default."""
    hints = typing.get_type_hints(SceneParams)
    fields = [("name", str, MISSING)]
    for f in dataclasses.fields(SceneParams):
        if f.name not in PHYSICS_FIELDS:
            fields.append((f.name, hints[f.name], field(default=f.default)))
    return dataclasses.make_dataclass("TaskConfig", fields)


TaskConfig = _task_schema()


@dataclass
class PhysicsConfig:
    kc: float = SceneParams.kc
    damping: float = SceneParams.damping
    gravity: float = SceneParams.gravity
    timestep: float = SceneParams.timestep
    contact_timeconst: float = SceneParams.contact_timeconst
    settle_time: float = SceneParams.settle_time
    threads: int | None = None  # MuJoCo threads per job; None: cores / parallel jobs


@dataclass
class MethodConfig:
    name: str = "robust"
    scenarios: int = 20  # S for robust; base always trains on the estimated pose alone (S = 1)


@dataclass
class PIBBConfig:
    """PI-BB's options (``conf/optimizer/pibb.yaml``), instantiated with the start mean and the
    per-weight exploration that ``sigma`` gives (:func:`mcexp.experiment.job.exploration`)."""

    _target_: str = "mcexp.core.optim.PIBB"
    popsize: int = 15  # R
    sigma: float = 0.005  # exploration: m the controls move per σ of any weight
    eliteness: float = 10.0
    covariance_decay: float = 0.95
    adapt_covariance: bool = False
    elitist: bool = True  # the best policy so far joins each update's average
    reuse: int = 0  # the previous update's best samples that join the next one's (K < R - 1)


@dataclass
class CMAESConfig:
    """CMA-ES's options (``conf/optimizer/cmaes.yaml``), through pycma."""

    _target_: str = "mcexp.core.optim.CMAES"
    popsize: int = 15  # R
    sigma: float = 0.005  # as PI-BB's: m of control motion per weight's σ0
    options: dict[str, Any] = field(default_factory=dict)  # further cma.CMAOptions


OPTIMIZERS = {PIBBConfig._target_: "pibb", CMAESConfig._target_: "cmaes"}
"""The optimiser classes a config may name, and their short names (in ``metrics.json``)."""


@dataclass
class BudgetConfig:
    """How long a training runs (``conf/budget/``): at most ``updates``, or until converged;
    the defaults are ``budget=fast``'s, the default group."""

    updates: int = 60  # the most updates
    tol: float = 0.01  # convergence: the best cost improved by less than tol (relative) ...
    patience: int = 5  # ... over this many updates (and by FLAT on its start)
    shrunk: float = 1.0  # ... with the exploration at most this fraction of its start (1: any)


@dataclass
class PolicyConfig:
    n_basis: int = 8
    duration: float = 2.0
    dt: float = 0.01
    alpha: float = 25.0


@dataclass
class CostConfig:
    alpha: list[float] = field(default_factory=lambda: [1.0, 1.0, 1.0, 1.0, 1e-3])
    d0: float = 1e-3
    l0: float = 25e-3
    k_t: float = 1e4
    k_r: float = 10.0
    terminal_length: float = 0.039  # L in Σ = diag(1, 1, L²): θ counts as the arc L·θ


@dataclass
class UncertaintyConfig:
    name: str = "camera"
    sigma_xy: float = PoseUncertainty.sigma_xy
    sigma_theta_deg: float = PoseUncertainty.sigma_theta_deg
    frame: str = PoseUncertainty.frame  # where the Gaussian acts: target, entrance, fixture
    pivot_depth: float = PoseUncertainty.pivot_depth  # frame=fixture: m below the entrance


@dataclass
class WorldConfig:
    name: str = "sim"  # sim: the model; proxy: per-trial physics from the ranges below
    pad_mu: float = 0.0  # relative half-ranges (0.3 is ±30 %)
    hole_mu: float = 0.0
    kc: float = 0.0
    damping: float = 0.0
    mass: float = 0.0
    grasp_offset: float = 0.0  # m along the peg
    latency: float = 0.0  # s, the largest delay of the set points
    setpoint_noise: float = 0.0  # m, standard deviation per physics step
    camera_bias_xy: float = 0.0  # m, half-range of the run's one bias
    camera_bias_theta_deg: float = 0.0  # degrees


@dataclass
class EvalConfig:
    trials: int = 20
    seed: int = 2024
    depth_fraction: float = SuccessCriteria.depth_fraction
    angle_tol_deg: float = SuccessCriteria.angle_tol_deg
    unstable_angle_deg: float = SuccessCriteria.unstable_angle_deg
    hold_tol: float = SuccessCriteria.hold_tol
    mu: float | None = None  # the test world's pad friction; None: the training task.mu
    video: bool = False


@dataclass
class Config:
    task: TaskConfig = MISSING  # type: ignore[valid-type]
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)
    method: MethodConfig = field(default_factory=MethodConfig)
    optimizer: Any = MISSING  # PIBBConfig or CMAESConfig (conf/optimizer/)
    budget: BudgetConfig = field(default_factory=BudgetConfig)
    policy: PolicyConfig = field(default_factory=PolicyConfig)
    cost: CostConfig = field(default_factory=CostConfig)
    uncertainty: UncertaintyConfig = field(default_factory=UncertaintyConfig)
    eval: EvalConfig = field(default_factory=EvalConfig)
    world: WorldConfig = field(default_factory=WorldConfig)
    seed: int = 0
    study: str = "table1"  # which table of the report a job belongs to (set by experiments)


def register() -> None:
    """Put the schemas in Hydra's ConfigStore (``mcexp_schema`` and one per group)."""
    cs = ConfigStore.instance()
    cs.store(name="mcexp_schema", node=Config)
    for group, node in (
        ("task", TaskConfig),
        ("physics", PhysicsConfig),
        ("method", MethodConfig),
        ("budget", BudgetConfig),
        ("policy", PolicyConfig),
        ("cost", CostConfig),
        ("uncertainty", UncertaintyConfig),
        ("eval", EvalConfig),
        ("world", WorldConfig),
    ):
        cs.store(group="schema", name=group, node=node)
    cs.store(group="schema", name="optimizer_pibb", node=PIBBConfig)
    cs.store(group="schema", name="optimizer_cmaes", node=CMAESConfig)
    if not OmegaConf.has_resolver("jobdir"):
        OmegaConf.register_new_resolver("jobdir", lambda s: s.replace("/", "_") or "default")


def scene_params(cfg: DictConfig) -> SceneParams:
    """SceneParams from ``task`` and ``physics``; out-of-range values raise ConfigError."""
    values = {k: v for k, v in OmegaConf.to_container(cfg.task).items() if k != "name"}
    values.update({k: cfg.physics[k] for k in PHYSICS_FIELDS})
    try:
        return SceneParams(**values)
    except SceneParamError as err:
        group = "physics" if err.field in PHYSICS_FIELDS else "task"
        raise ConfigError(f"{group}.{err.detail}") from None
    except TypeError as err:
        raise ConfigError(f"task: {err}") from None


def cost_params(cfg: DictConfig) -> CostParams:
    c = cfg.cost
    return CostParams(
        alpha=tuple(c.alpha),
        mu=cfg.task.mu,
        d0=c.d0,
        l0=c.l0,
        k0=(c.k_t, c.k_t, c.k_r),
        terminal=(1.0, 1.0, c.terminal_length**2),
    )


def pose_uncertainty(cfg: DictConfig) -> PoseUncertainty:
    """The camera's pose error of ``cfg.uncertainty``; bad values raise ConfigError."""
    u = cfg.uncertainty
    try:
        return PoseUncertainty(
            float(u.sigma_xy), float(u.sigma_theta_deg), str(u.frame), float(u.pivot_depth)
        )
    except UncertaintyError as err:
        raise ConfigError(err.args[0]) from None


def optimizer_name(cfg: DictConfig) -> str:
    """The short name (``pibb``, ``cmaes``) of the optimiser ``cfg.optimizer`` instantiates."""
    return OPTIMIZERS[cfg.optimizer._target_]


def world_ranges(cfg: DictConfig) -> WorldRanges:
    """The test world of ``cfg.world``; bad values raise ConfigError naming the key."""
    w = OmegaConf.to_container(cfg.world)
    try:
        return WorldRanges(**w)
    except WorldError as err:
        raise ConfigError(err.args[0]) from None


def criteria(cfg: DictConfig) -> SuccessCriteria:
    e = cfg.eval
    return SuccessCriteria(
        depth_fraction=e.depth_fraction,
        angle_tol_deg=e.angle_tol_deg,
        unstable_angle_deg=e.unstable_angle_deg,
        hold_tol=e.hold_tol,
    )


def _need(ok: bool, key: str, value, accepted: str) -> None:
    if not ok:
        raise ConfigError(f"{key}={value!r}: must be {accepted}")


def validate(cfg: DictConfig) -> SceneParams:
    """Check every value a job uses; raise ConfigError (one line) at the first bad one."""
    m, o, b, p, e = cfg.method, cfg.optimizer, cfg.budget, cfg.policy, cfg.eval
    _need(
        m.name in ("base", "robust", "robust_dr"),
        "method.name",
        m.name,
        "'base', 'robust' or 'robust_dr'",
    )
    _need(m.scenarios >= 1, "method.scenarios", m.scenarios, "an integer >= 1 (S)")
    target = o.get("_target_")
    _need(target in OPTIMIZERS, "optimizer._target_", target, " or ".join(OPTIMIZERS))
    _need(o.popsize >= 2, "optimizer.popsize", o.popsize, "an integer >= 2 (R)")
    _need(o.sigma > 0, "optimizer.sigma", o.sigma, "> 0")
    if "reuse" in o:
        _need(
            0 <= o.reuse <= o.popsize - 2,
            "optimizer.reuse",
            o.reuse,
            f"an integer in [0, {o.popsize - 2}] (popsize - 2: two new samples an update)",
        )
    _need(b.updates >= 1, "budget.updates", b.updates, "an integer >= 1")
    _need(b.tol >= 0, "budget.tol", b.tol, ">= 0")
    _need(b.patience >= 1, "budget.patience", b.patience, "an integer >= 1")
    _need(0 < b.shrunk <= 1, "budget.shrunk", b.shrunk, "in (0, 1]")
    _need(p.n_basis >= 1, "policy.n_basis", p.n_basis, "an integer >= 1")
    _need(p.duration > 0, "policy.duration", p.duration, "> 0 seconds")
    _need(p.dt > 0, "policy.dt", p.dt, "> 0 seconds")
    steps = p.duration / p.dt if p.dt > 0 else 0
    _need(
        abs(steps - round(steps)) < 1e-9 * max(1, steps),
        "policy.duration",
        p.duration,
        f"a whole multiple of policy.dt={p.dt}",
    )
    pose_uncertainty(cfg)
    world = world_ranges(cfg)
    _need(
        m.name != "robust_dr" or not world.is_model,
        "method.name",
        m.name,
        "used with world=proxy: robust_dr draws its scenarios' physics from the world's "
        "ranges, and world=sim has none",
    )
    _need(
        world.latency < p.duration,
        "world.latency",
        world.latency,
        f"shorter than the policy's duration ({p.duration} s)",
    )
    _need(e.trials >= 1, "eval.trials", e.trials, "an integer >= 1")
    _need(e.mu is None or e.mu >= 0, "eval.mu", e.mu, "null (the training task.mu) or >= 0")
    _need(
        len(cfg.cost.alpha) == 5 and all(a >= 0 for a in cfg.cost.alpha),
        "cost.alpha",
        list(cfg.cost.alpha),
        "five non-negative weights",
    )
    for key in ("d0", "l0", "k_t", "k_r", "terminal_length"):
        _need(cfg.cost[key] > 0, f"cost.{key}", cfg.cost[key], "> 0")
    _need(cfg.seed >= 0, "seed", cfg.seed, "an integer >= 0")
    _need(e.seed >= 0, "eval.seed", e.seed, "an integer >= 0")
    threads = cfg.physics.threads
    _need(threads is None or threads >= 1, "physics.threads", threads, "null or >= 1")
    scene = scene_params(cfg)
    ratio = p.dt / scene.timestep
    _need(
        abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1,
        "policy.dt",
        p.dt,
        f"a whole multiple of physics.timestep={scene.timestep}",
    )
    try:
        criteria(cfg)
    except ValueError as err:
        raise ConfigError(f"eval: {err}") from None
    return scene


def threads_for_job(cfg: DictConfig, parallel_jobs: int) -> int:
    """MuJoCo threads for one job: ``physics.threads``, else cores shared by parallel jobs."""
    if cfg.physics.threads:
        return int(cfg.physics.threads)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, math.floor((cores or 1) / max(1, parallel_jobs)))
