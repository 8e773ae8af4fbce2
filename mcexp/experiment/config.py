"""Structured config schemas (Hydra's ConfigStore) and the checks a config passes before any
simulation.

Groups and their public keys (documented contract): ``task`` (the scene: ``task.name``,
``task.chamfer_ratio``, ``task.mu`` pad–object friction, ``task.mu_hole`` … every geometric
field of :class:`~mcexp.sim.scene.SceneParams`), ``physics`` (``k_c``, damping, timestep …),
``method`` (``method.name`` base, robust or robust_dr, ``method.scenarios`` = S; or one of
:data:`UNTRAINED`, ``straight`` and ``spiral``, which train nothing, the spiral with its rule's
constants ``method.radius_sigmas`` … :class:`~mcexp.core.spiral.SpiralRule`), ``optimizer``
(``_target_`` the class, ``optimizer.popsize`` = R, ``optimizer.sigma`` and every other
keyword option of the class), ``budget`` (``budget.updates``, ``budget.tol``,
``budget.patience``, ``budget.shrunk``), ``policy`` (DMP basis count, duration, dt, and the
DMP's ``alpha`` and ``width``), ``cost`` (α1…α5, ``d0``, ``l0``, ``k_t``, ``k_r``,
``terminal`` pose or tip, ``saturate``), ``uncertainty``
(``uncertainty.sigma_xy`` in m, ``uncertainty.sigma_theta_deg``, ``uncertainty.frame`` and
``uncertainty.pivot_depth``: :mod:`mcexp.core.uncertainty`), ``eval`` (``eval.trials``,
``eval.seed``, success thresholds), ``world`` (the test world: ``world.name`` sim or proxy and
the proxy's ranges, :mod:`mcexp.core.world`), and the top-level ``seed``.

Each default is declared once.  Where a group's keys are a class's parameters, its schema is
made from the class: ``task`` and ``physics`` from SceneParams' fields, ``optimizer`` from the
optimiser's ``__init__`` signature, ``policy``'s ``alpha`` and ``width`` from the DMP's,
``uncertainty``, ``world`` and ``eval``'s thresholds from PoseUncertainty, WorldRanges and
SuccessCriteria, ``cost`` from CostParams' defaults; the YAML files in ``conf/`` hold only
what differs from their schema.  Each value is checked once (:func:`validate`).
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import math
import os
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from hydra import compose, initialize_config_dir
from hydra.core.config_store import ConfigStore
from hydra.utils import instantiate
from omegaconf import MISSING, DictConfig, OmegaConf

from mcexp.core import optim
from mcexp.core.costs import TERMINAL_SPACES, CostParams, capture_scale
from mcexp.core.dmp import DMP
from mcexp.core.errors import ParamError
from mcexp.core.params import SceneParamError, SceneParams
from mcexp.core.spiral import SpiralRule
from mcexp.core.uncertainty import PoseUncertainty, UncertaintyError
from mcexp.core.world import WorldError, WorldRanges
from mcexp.experiment.memory import available_memory, gib, largest_arrays, peak_bytes
from mcexp.experiment.rlconfig import RLConfig, hold_check, rl_checks
from mcexp.sim.success import SuccessCriteria

__all__ = [
    "METHODS",
    "STARTS",
    "UNTRAINED",
    "Config",
    "ConfigError",
    "check_memory",
    "cost_params",
    "criteria",
    "optimizer_name",
    "policy_dmp",
    "pose_uncertainty",
    "register",
    "scene_params",
    "spiral_rule",
    "validate",
    "world_ranges",
]

PHYSICS_FIELDS = ("kc", "damping", "gravity", "timestep", "contact_timeconst", "settle_time")
N_CONTROLS = 4
"""The DMP's dimensions K: the two pads' planar controls (u1x, u1y, u2x, u2y)."""


class ConfigError(ValueError):
    """A config value is out of range: the message names the key, the value and what is
    accepted, in one line."""


# The schemas.  Where a group's keys are a class's parameters, the schema is made from the
# class (its dataclass fields or its __init__'s keyword options, with their defaults): each
# default is declared once, by the class, and a group's YAML file holds only what differs.


def _fields(cls, names: tuple[str, ...] | None = None) -> list[tuple]:
    """``make_dataclass`` fields for the dataclass ``cls``'s fields (``names`` alone, in their
    order, if given), each with the class's type and default."""
    hints = typing.get_type_hints(cls)
    by_name = {f.name: f for f in dataclasses.fields(cls)}
    return [(n, hints[n], field(default=by_name[n].default)) for n in names or by_name]


def _options(cls) -> list[tuple]:
    """``make_dataclass`` fields for the keyword options of ``cls.__init__``, each with its
    annotated type and default (a mapping default: a dict field holding a copy)."""
    hints = typing.get_type_hints(cls.__init__)
    out = []
    for p in inspect.signature(cls.__init__).parameters.values():
        if p.kind is not p.KEYWORD_ONLY:
            continue
        if isinstance(p.default, Mapping):
            out.append(
                (p.name, dict[str, Any], field(default_factory=functools.partial(dict, p.default)))
            )
        else:
            out.append((p.name, hints[p.name], field(default=p.default)))
    return out


def _schema(name: str, fields: list[tuple], doc: str):
    return dataclasses.make_dataclass(name, fields, namespace={"__doc__": doc})


TaskConfig = _schema(
    "TaskConfig",
    [("name", str, MISSING)]
    + _fields(
        SceneParams,
        tuple(f.name for f in dataclasses.fields(SceneParams) if f.name not in PHYSICS_FIELDS),
    ),
    "``task``: a name plus every non-physics field of SceneParams, with its default.",
)

PhysicsConfig = _schema(
    "PhysicsConfig",
    _fields(SceneParams, PHYSICS_FIELDS) + [("threads", int | None, field(default=None))],
    "``physics``: SceneParams' physics fields, and ``threads``, MuJoCo threads per job "
    "(None: the cores shared by the jobs running side by side).",
)


METHODS = ("base", "robust", "robust_dr", "straight", "spiral", "ppo")
"""The methods a config may name (``method.name``)."""
UNTRAINED = ("straight", "spiral")
"""The methods that train nothing: the straight insertion (the DMP at Θ = 0) and the spiral
search (:mod:`mcexp.core.spiral`); their jobs only test."""


@dataclass
class MethodConfig:
    name: str = "robust"
    scenarios: int = 20  # S for robust; base always trains on the estimated pose alone (S = 1)


STARTS = ("straight", "spiral")
"""Where a robust training may start (``method.start``): the straight insertion (Θ = 0) or
the spiral search's set points projected onto the DMP
(:func:`mcexp.experiment.job.start_weights`)."""


@dataclass
class RobustMethodConfig(MethodConfig):
    """``method=robust`` and ``method=robust_dr``: MethodConfig and ``start``, the weights the
    training starts from (one of :data:`STARTS`).  The default, ``spiral``, was chosen by the
    ``start`` stage's rule on validation poses only: over the 15 Table I robust jobs at the
    default budget it inserted 279 of 300 against the straight start's 252 (better on 9 jobs,
    worse on 2, one-sided Wilcoxon p = 0.0078)."""

    start: str = "spiral"


SpiralMethodConfig = dataclasses.make_dataclass(
    "SpiralMethodConfig",
    [("name", str, field(default="spiral")), *_fields(SpiralRule)],
    bases=(MethodConfig,),
    namespace={
        "__doc__": "``method=spiral``: MethodConfig with the name ``spiral`` and the fields of "
        "SpiralRule, the spiral's rule, with their defaults (``method.scenarios`` unused)."
    },
)


SIGMA = 0.005
"""``optimizer.sigma``'s default: how far (m) one standard deviation of any DMP weight moves
the controls at most (each weight's own: :func:`mcexp.experiment.job.exploration`)."""


def _optimizer_schema(cls):
    """The options of an optimiser class: ``_target_`` (the class), its keyword options with
    their defaults, and ``sigma`` (m of control motion) after ``popsize``."""
    options = _options(cls)
    at = [o[0] for o in options].index("popsize") + 1
    options.insert(at, ("sigma", float, field(default=SIGMA)))
    target = ("_target_", str, field(default=f"{optim.__name__}.{cls.__name__}"))
    doc = (
        f"``optimizer`` for {cls.__name__}: made from its __init__ (every option, its default); "
        "instantiated with the start mean and the per-weight exploration ``sigma`` gives."
    )
    return _schema(f"{cls.__name__}Config", [target, *options], doc)


OPTIMIZER_SCHEMAS = {name: _optimizer_schema(cls) for name, cls in optim.OPTIMIZERS.items()}
"""Per short name (``pibb``, ``cmaes``), the schema of ``conf/optimizer/<name>.yaml``."""
PIBBConfig, CMAESConfig = OPTIMIZER_SCHEMAS["pibb"], OPTIMIZER_SCHEMAS["cmaes"]
OPTIMIZERS = {schema._target_: name for name, schema in OPTIMIZER_SCHEMAS.items()}
"""The optimiser classes a config may name, and their short names (in ``metrics.json``)."""


@dataclass
class BudgetConfig:
    """How long a training runs (``conf/budget/``): at most ``updates``, or until converged;
    the defaults are ``budget=fast``'s (the default group is ``budget=fixed``)."""

    updates: int = 60  # the most updates
    tol: float = 0.01  # convergence: the best cost improved by less than tol (relative) ...
    patience: int = 5  # ... over this many updates (and by FLAT on its start)
    shrunk: float = 1.0  # ... with the exploration at most this fraction of its start (1: any)


PolicyConfig = _schema(
    "PolicyConfig",
    [
        ("n_basis", int, field(default=8)),  # P, basis functions per control
        ("duration", float, field(default=2.0)),  # T (s)
        ("dt", float, field(default=0.01)),  # s between the policy's set points
        *_options(DMP),  # alpha, width: the DMP's own
    ],
    "``policy``: the DMP of the four pad controls; ``n_basis``, ``duration`` and ``dt`` are "
    "declared here, the DMP's keyword options come from its __init__.",
)


@dataclass
class CostConfig:
    """``cost``: Eq. J_i's weights and constants, CostParams' defaults (``K0 = diag(k_t, k_t,
    k_r)``, ``Σ = diag(1, 1, L²)`` with ``L = terminal_length``: θ counts as the arc L·θ), and
    where the terminal term measures (``terminal``: ``pose`` or ``tip``, ``saturate``)."""

    alpha: list[float] = field(default_factory=lambda: list(CostParams.alpha))
    d0: float = CostParams.d0
    l0: float = CostParams.l0
    k_t: float = CostParams.k0[0]
    k_r: float = CostParams.k0[2]
    terminal_length: float = math.sqrt(CostParams.terminal[2])
    # where the terminal cost measures: "pose" (Eq. Phiz, the paper's) or "tip" (every peg's
    # tip against its bore point, mcexp.core.costs.tip_terminal_cost); with "tip", saturate
    # bounds each peg's term at the bore mouth's squared width (capture_scale: the geometry's)
    terminal: str = CostParams.terminal_space
    saturate: bool = True


UncertaintyConfig = _schema(
    "UncertaintyConfig",
    [("name", str, field(default="camera")), *_fields(PoseUncertainty)],
    "``uncertainty``: a name and PoseUncertainty's fields (frame: target, entrance, fixture).",
)

WorldConfig = _schema(
    "WorldConfig",
    _fields(WorldRanges),
    "``world``: WorldRanges' fields (sim: the model; proxy: per-trial physics from the ranges).",
)

EvalConfig = _schema(
    "EvalConfig",
    [("trials", int, field(default=20)), ("seed", int, field(default=2024))]
    + _fields(SuccessCriteria)
    + [("mu", float | None, field(default=None)), ("video", bool, field(default=False))],
    "``eval``: the paired test trials and their seed, SuccessCriteria's thresholds, ``mu`` the "
    "test world's pad friction (None: the training task.mu), ``video``.",
)


@dataclass
class Config:
    task: TaskConfig = MISSING  # type: ignore[valid-type]
    physics: PhysicsConfig = field(default_factory=PhysicsConfig)  # type: ignore[valid-type]
    method: MethodConfig = field(default_factory=MethodConfig)
    optimizer: Any = MISSING  # PIBBConfig or CMAESConfig (conf/optimizer/)
    budget: BudgetConfig = field(default_factory=BudgetConfig)
    policy: PolicyConfig = field(default_factory=PolicyConfig)  # type: ignore[valid-type]
    cost: CostConfig = field(default_factory=CostConfig)
    uncertainty: UncertaintyConfig = field(default_factory=UncertaintyConfig)  # type: ignore[valid-type]
    eval: EvalConfig = field(default_factory=EvalConfig)  # type: ignore[valid-type]
    world: WorldConfig = field(default_factory=WorldConfig)  # type: ignore[valid-type]
    rl: RLConfig = field(default_factory=RLConfig)
    seed: int = 0
    study: str = "table1"  # which table of the report a job belongs to (set by experiments)


CONF_DIR = Path(__file__).resolve().parents[2] / "conf"
"""The app's config folder (``conf/``)."""


def compose_config(overrides: Sequence[str]) -> DictConfig:
    """The app's config composed from ``overrides`` (Hydra's command-line syntax, e.g.
    ``["+task=pih", "physics=uncalibrated"]``), as a job of the app gets it."""
    register()
    with initialize_config_dir(config_dir=str(CONF_DIR), version_base="1.3"):
        return compose("config", overrides=list(overrides))


def register() -> None:
    """Put the schemas in Hydra's ConfigStore (``mcexp_schema`` and one per group)."""
    cs = ConfigStore.instance()
    cs.store(name="mcexp_schema", node=Config)
    cs.store(group="schema", name="method_spiral", node=SpiralMethodConfig)
    cs.store(group="schema", name="method_robust", node=RobustMethodConfig)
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
        ("rl", RLConfig),
    ):
        cs.store(group="schema", name=group, node=node)
    for name, node in OPTIMIZER_SCHEMAS.items():
        cs.store(group="schema", name=f"optimizer_{name}", node=node)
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


def policy_dmp(cfg: DictConfig) -> DMP:
    """The DMP of ``cfg.policy`` over the four pad controls; bad values raise ConfigError."""
    try:
        return DMP(N_CONTROLS, **OmegaConf.to_container(cfg.policy))
    except ParamError as err:
        raise ConfigError(f"policy.{err}") from None


@functools.lru_cache(maxsize=64)
def _checked_policy(policy: tuple) -> tuple[float, float, int]:
    """``(dt, duration, K·P)`` of the DMP the policy's ``(key, value)`` pairs make, once per
    policy (the DMP integrates its modes when built: a sweep's jobs share one policy)."""
    dmp = policy_dmp(OmegaConf.create({"policy": dict(policy)}))
    return dmp.dt, dmp.duration, dmp.n_weights


def cost_params(cfg: DictConfig, scene: SceneParams | None = None) -> CostParams:
    """Eq. J_i's parameters of ``cfg.cost`` (and ``task.mu``); bad values raise ConfigError.

    With ``cost.terminal=tip`` the tips and the capture scale come from the scene's geometry
    (``scene``, default the config's): every peg's tip in the object frame, and
    ``C = (2 c + clearance)² / d0²`` (:func:`~mcexp.core.costs.capture_scale`) with
    ``cost.saturate``.
    """
    c = cfg.cost
    _need(
        c.terminal in TERMINAL_SPACES,
        "cost.terminal",
        c.terminal,
        f"one of {', '.join(TERMINAL_SPACES)}",
    )
    tips, capture = (), None
    if c.terminal == "tip":
        geometry = scene_params(cfg) if scene is None else scene
        tips = tuple((float(x), -geometry.tip_drop) for x in geometry.peg_offsets)
        if c.saturate:
            capture = capture_scale(geometry.chamfer, geometry.clearance, c.d0)
    try:
        return CostParams(
            alpha=tuple(c.alpha),
            mu=cfg.task.mu,
            d0=c.d0,
            l0=c.l0,
            k0=(c.k_t, c.k_t, c.k_r),
            terminal=(1.0, 1.0, c.terminal_length**2),
            terminal_space=c.terminal,
            tips=tips,
            capture=capture,
        )
    except ValueError as err:
        raise ConfigError(f"cost: {err}") from None


def pose_uncertainty(cfg: DictConfig) -> PoseUncertainty:
    """The camera's pose error of ``cfg.uncertainty``; bad values raise ConfigError."""
    u = cfg.uncertainty
    try:
        return PoseUncertainty(
            float(u.sigma_xy), float(u.sigma_theta_deg), str(u.frame), float(u.pivot_depth)
        )
    except UncertaintyError as err:
        raise ConfigError(err.args[0]) from None


def spiral_rule(cfg: DictConfig) -> SpiralRule:
    """The spiral's rule of ``cfg.method`` (``method=spiral``); bad values raise ConfigError."""
    m = cfg.method
    try:
        return SpiralRule(**{f.name: m[f.name] for f in dataclasses.fields(SpiralRule)})
    except ParamError as err:
        raise ConfigError(f"method.{err}") from None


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
    """The success thresholds of ``cfg.eval``; bad values raise ConfigError."""
    e = cfg.eval
    try:
        return SuccessCriteria(
            depth_fraction=e.depth_fraction,
            angle_tol_deg=e.angle_tol_deg,
            unstable_angle_deg=e.unstable_angle_deg,
            hold_tol=e.hold_tol,
        )
    except ValueError as err:
        raise ConfigError(f"eval: {err}") from None


def _need(ok: bool, key: str, value, accepted: str) -> None:
    if not ok:
        raise ConfigError(f"{key}={value!r}: must be {accepted}")


def validate(cfg: DictConfig) -> SceneParams:
    """Check every value a job uses; raise ConfigError (one line) at the first bad one.

    Each value is checked in one place: here, that every number is finite and the keys no
    class takes (method, budget, seeds, counts) and the rules between groups; every other
    value by the class that takes it, built here once from the config (the scene, the DMP,
    the optimiser, the camera's error, the test world, the cost, the success criteria), its
    error naming the key.  Before the DMP and the optimiser are built, the job's largest
    arrays are estimated and a job the machine's memory cannot hold is refused
    (:func:`check_memory`).  Returns the scene's parameters.
    """
    _check_finite(cfg)
    _check_own_keys(cfg)
    scene = scene_params(cfg)
    check_memory(cfg, scene)
    dt, duration, n_weights = _checked_policy(tuple(OmegaConf.to_container(cfg.policy).items()))
    ratio = dt / scene.timestep
    _need(
        abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1,
        "policy.dt",
        cfg.policy.dt,
        f"a whole multiple of physics.timestep={scene.timestep}",
    )
    _need(*hold_check(cfg.rl.hold, round(duration / dt)))
    _check_optimizer(cfg, n_weights)
    pose_uncertainty(cfg)
    world = world_ranges(cfg)
    _need(
        cfg.method.name != "robust_dr" or not world.is_model,
        "method.name",
        cfg.method.name,
        "used with world=proxy: robust_dr draws its scenarios' physics from the world's "
        "ranges, and world=sim has none",
    )
    _need(
        world.latency < duration,
        "world.latency",
        world.latency,
        f"shorter than the policy's duration ({duration} s)",
    )
    if cfg.eval.mu is not None:  # the test world: the scene with the pads' friction eval.mu
        try:
            scene.with_(mu=cfg.eval.mu)
        except SceneParamError as err:
            raise ConfigError(f"eval.{err.detail} (null: the training task.mu)") from None
    if cfg.method.name == "spiral":
        spiral_rule(cfg)
    cost_params(cfg, scene)
    criteria(cfg)
    return scene


def _check_finite(cfg: DictConfig) -> None:
    """Every float of the config is finite (``optimizer.options``, pycma's own, aside)."""
    values = {k: OmegaConf.select(cfg, k) for k in cfg if k != "hydra"}
    values = {
        k: OmegaConf.to_container(v, resolve=True) if OmegaConf.is_config(v) else v
        for k, v in values.items()
    }
    for key, value in _floats(values):
        numbers = value if isinstance(value, list) else [value]
        if not all(math.isfinite(v) for v in numbers if isinstance(v, float)):
            raise ConfigError(f"{key}={value!r}: must be a finite number (not nan or inf)")


def _floats(node: dict, prefix: str = ""):
    """``(key, value)`` for every float or list leaf of a plain config."""
    for key, value in node.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and name != "optimizer.options":
            yield from _floats(value, f"{name}.")
        elif isinstance(value, float | list):
            yield name, value


def _check_own_keys(cfg: DictConfig) -> None:
    """The keys that no class checks: the method, the optimiser's class, the budget, the
    counts and seeds, the threads."""
    m, b, e = cfg.method, cfg.budget, cfg.eval
    _need(m.name in METHODS, "method.name", m.name, "one of " + ", ".join(map(repr, METHODS)))
    _need(m.scenarios >= 1, "method.scenarios", m.scenarios, "an integer >= 1 (S)")
    if "start" in m:
        _need(m.start in STARTS, "method.start", m.start, " or ".join(map(repr, STARTS)))
    for ok, key, value, accepted in rl_checks(cfg.rl):
        _need(ok, key, value, accepted)
    target = cfg.optimizer.get("_target_")
    _need(target in OPTIMIZERS, "optimizer._target_", target, " or ".join(OPTIMIZERS))
    _need(b.updates >= 1, "budget.updates", b.updates, "an integer >= 1")
    _need(b.tol >= 0, "budget.tol", b.tol, ">= 0")
    _need(b.patience >= 1, "budget.patience", b.patience, "an integer >= 1")
    _need(0 < b.shrunk <= 1, "budget.shrunk", b.shrunk, "in (0, 1]")
    _need(e.trials >= 1, "eval.trials", e.trials, "an integer >= 1")
    _need(cfg.seed >= 0, "seed", cfg.seed, "an integer >= 0")
    _need(e.seed >= 0, "eval.seed", e.seed, "an integer >= 0")
    _need(
        cfg.cost.terminal_length > 0,
        "cost.terminal_length",
        cfg.cost.terminal_length,
        "> 0 (m: the terminal cost counts an angle θ as the arc L·θ)",
    )
    threads = cfg.physics.threads
    _need(threads is None or threads >= 1, "physics.threads", threads, "null or >= 1")


def _check_optimizer(cfg: DictConfig, n_weights: int) -> None:
    """The optimiser's own checks: its class built once from ``cfg.optimizer`` (as a job
    builds it, at the origin)."""
    factory = instantiate(cfg.optimizer, _partial_=True, _convert_="all")
    try:
        factory(mean=np.zeros(n_weights))
    except ParamError as err:
        raise ConfigError(f"optimizer.{err}") from None
    except ValueError as err:
        raise ConfigError(f"optimizer: {err}") from None


def check_memory(cfg: DictConfig, scene: SceneParams, available: int | None = None) -> None:
    """Refuse, naming the keys, a job whose largest arrays (:mod:`mcexp.experiment.memory`)
    need more than the memory ``available`` (default: what the machine has free at the call)."""
    p, o = cfg.policy, cfg.optimizer
    if not (p.dt > 0 and p.duration > 0 and p.n_basis >= 1):
        return  # the DMP refuses these, naming the key
    steps = round(p.duration / p.dt) * max(1, round(p.dt / scene.timestep))
    trains = cfg.method.name not in UNTRAINED  # an untrained method only tests
    arrays = largest_arrays(
        popsize=max(0, o.popsize) if trains else 0,
        scenarios=max(1, cfg.method.scenarios) if trains and cfg.method.name != "base" else 1,
        trials=max(1, cfg.eval.trials),
        steps=steps,
        weights=N_CONTROLS * p.n_basis,
        duration=p.duration,
        proxy=cfg.world.name == "proxy",
    )
    need = peak_bytes(arrays)
    available = available_memory() if available is None else available
    if available is None or need <= available:
        return
    big = arrays[0]
    base = cfg.method.name == "base" or not trains  # one scenario whatever method.scenarios says
    keys = [f"{k}={OmegaConf.select(cfg, k)}" for k in big.keys if not (base and "scen" in k)]
    raise ConfigError(
        f"{', '.join(keys)}: the job needs about {gib(need)} of memory, more than the "
        f"{gib(available)} available (its {big.name} alone take {gib(big.nbytes)}: "
        f"{big.counted}); accepted: smaller values, whose arrays fit"
    )


def threads_for_job(cfg: DictConfig, parallel_jobs: int) -> int:
    """MuJoCo threads for one job: ``physics.threads``, else cores shared by parallel jobs."""
    if cfg.physics.threads:
        return int(cfg.physics.threads)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, math.floor((cores or 1) / max(1, parallel_jobs)))
