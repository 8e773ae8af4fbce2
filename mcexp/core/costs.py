"""The paper's cost (Section II-C): friction cone, squeeze, stability, terminal and regularisation.

All functions are batched over leading dimensions, typically ``(R, S, T)`` (rollouts,
scenarios, time) followed by ``N`` contacts and the 2-D vector axis.  Every term is unitless;
``d0`` sets the problem's length scale.

Numerical guarantees: for any finite input every cost is finite and non-negative apart from
the stability cost (which is negative for grasps stiffer than the reference ``K0``).  The
barrier-like terms grow with the violation they measure and saturate only at
:data:`COST_CAP`, far beyond any value a rollout can produce.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mcexp.core import model

__all__ = [
    "COMPONENTS",
    "COST_CAP",
    "STABILITY_EPS",
    "TERMINAL_SPACES",
    "CostParams",
    "capture_scale",
    "friction_cone",
    "friction_cost",
    "psi",
    "regularisation_cost",
    "running_integrands",
    "squeeze_cost",
    "stability_cost",
    "terminal_cost",
    "terminal_weight",
    "tip_terminal_cost",
    "total_cost",
]

COST_CAP = 1e100
"""Every cost term saturates at this finite value instead of overflowing."""

STABILITY_EPS = 1e-8
"""Below ``det(∂zzW K0⁻¹) = STABILITY_EPS`` the stability cost switches to its linear barrier."""

TERMINAL_SPACES = ("pose", "tip")
"""Where the terminal cost measures the error: ``pose``, the object pose of Eq. Phiz (the
paper's); ``tip``, the points that must reach the bores (:func:`tip_terminal_cost`)."""

COMPONENTS = ("total", "terminal", "friction", "squeeze", "stability", "regularisation")
"""Names of the labelled cost vector returned by :func:`total_cost`, total first."""


_SAFE = 1e100
"""Below this magnitude products and squares of differences cannot overflow."""


def _scaled(u: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray | float]:
    """``u − c = scale · e`` with ``e`` of moderate size, without overflow.

    Ordinary inputs take the fast path (``scale = 1``).  Otherwise ``scale`` (shape ``(...)``)
    is the largest component of ``u`` and ``c`` per vector and ``|e| ≤ 2``.
    """
    u, c = np.asarray(u, dtype=float), np.asarray(c, dtype=float)
    with np.errstate(over="ignore", invalid="ignore"):
        e = u - c
    if np.abs(e).max(initial=0.0) < _SAFE:
        return e, 1.0
    scale = np.maximum(np.max(np.abs(u), axis=-1), np.max(np.abs(c), axis=-1))
    scale = np.where(scale > 0, scale, 1.0)
    return u / scale[..., None] - c / scale[..., None], scale


def _times(scale: np.ndarray, value: np.ndarray) -> np.ndarray:
    """``scale · value`` clipped to ``±COST_CAP``; 0 where ``value`` is 0, even for huge scale."""
    with np.errstate(over="ignore", invalid="ignore"):
        out = np.clip(scale * value, -COST_CAP, COST_CAP)
    return np.where(value == 0, 0.0, out)


def friction_cone(mu, n: np.ndarray, f: np.ndarray) -> np.ndarray:
    """``F_cone(μ, n, f) = −μ nᵀf − √(fᵀf − (nᵀf)²)`` (Eq. F_cone), shape ``(...)``.

    Non-negative exactly when ``f`` lies in the friction cone about the inward direction
    ``−n`` (``n``: outward unit normal).  Positively homogeneous in ``f``, which is used to
    evaluate it without overflow: the result is clipped to ``±COST_CAP``.
    """
    f = np.asarray(f, dtype=float)
    n = np.asarray(n, dtype=float)
    if np.abs(f).max(initial=0.0) < _SAFE:
        return _cone_unit(mu, n, f)
    scale = np.max(np.abs(f), axis=-1)
    scale = np.where(scale > 0, scale, 1.0)
    return _times(scale, _cone_unit(mu, n, f / scale[..., None]))


def _cone_unit(mu, n: np.ndarray, f: np.ndarray) -> np.ndarray:
    """Eq. F_cone for ``f`` of moderate size (no overflow guard)."""
    normal = np.sum(n * f, axis=-1)
    tangential = np.sqrt(np.maximum(np.sum(f * f, axis=-1) - normal**2, 0.0))
    return -np.asarray(mu, dtype=float) * normal - tangential


def psi(x: np.ndarray) -> np.ndarray:
    """``ψ(x) = (1 + tanh x)/2`` (Eq. psi_x): ψ → 1 inside the cone, ψ → 0 outside."""
    return 0.5 * (1.0 + np.tanh(x))


def _neg_log_psi(x: np.ndarray) -> np.ndarray:
    """``−log ψ(x) = softplus(−2x) = log(1 + e^{−2x})``, stable for all finite ``x``."""
    x = np.asarray(x, dtype=float)
    return 2.0 * np.maximum(-x, 0.0) + np.log1p(np.exp(-2.0 * np.abs(x)))


def friction_cost(mu, n: np.ndarray, u: np.ndarray, c: np.ndarray, d0: float) -> np.ndarray:
    """``C^fr_i = −log ψ(F_cone(μ_i, n_i, (u_i − c_i)/d0))`` (Eq. c_fr), shape ``(...)``.

    ``u − c`` is the direction of the impedance force (Eq. f_i).  About ``log 2`` on the cone's
    boundary, → 0 deep inside, and growing like ``2|F_cone|`` outside: a soft barrier.  ``mu``
    broadcasts against the leading shape (a scalar, or one value per contact).
    """
    e, scale = _scaled(u, c)
    with np.errstate(over="ignore"):
        ratio = scale / d0
    x = _times(ratio, _cone_unit(mu, np.asarray(n, dtype=float), e))
    return np.minimum(_neg_log_psi(x), COST_CAP)


def squeeze_cost(u: np.ndarray, c: np.ndarray, l0: float, d0: float) -> np.ndarray:
    """``C^E_i = (‖u_i − c_i‖ − l0)² / (2 d0²)`` (Eq. C_E), shape ``(...)``.

    Penalises squeezing deeper or shallower than the intended depth ``l0``.
    """
    e, scale = _scaled(u, c)
    dist = _times(scale, np.hypot(e[..., 0], e[..., 1]))
    gap = np.abs(dist - l0) / d0
    with np.errstate(over="ignore"):
        return np.minimum(0.5 * gap * gap, COST_CAP)


def _det3(a: np.ndarray) -> np.ndarray:
    """Determinant of ``(..., 3, 3)`` matrices by cofactor expansion (vectorised, no LAPACK)."""
    return (
        a[..., 0, 0] * (a[..., 1, 1] * a[..., 2, 2] - a[..., 1, 2] * a[..., 2, 1])
        - a[..., 0, 1] * (a[..., 1, 0] * a[..., 2, 2] - a[..., 1, 2] * a[..., 2, 0])
        + a[..., 0, 2] * (a[..., 1, 0] * a[..., 2, 1] - a[..., 1, 1] * a[..., 2, 0])
    )


def stability_cost(hess: np.ndarray, k0: np.ndarray) -> np.ndarray:
    """``C^st = −log det(∂zzW K0⁻¹)`` (Eq. C_st), shape ``(...)``, with a finite barrier.

    ``k0`` is the reference stiffness ``K0 = diag(k_t, k_t, k_r)``, given as its diagonal
    ``(3,)`` or as a ``(3, 3)`` matrix.  For the dual-arm grasp this is Eq. c_st:dual,
    ``−log(2k_c³/(k_t² k_r) (u1 − u2)·(c1 − c2))``.

    Barrier: where ``d = det(∂zzW K0⁻¹) < ε = STABILITY_EPS`` (nearly or truly unstable) the
    cost continues along the tangent of ``−log`` at ``ε``: ``−log ε + (ε − d)/ε``.  It is
    continuous with a continuous slope, about ``18.4`` at ``d = 0`` and rising by ``1/ε`` per
    unit of ``d`` below that, so crossing the controls costs orders of magnitude more than any
    stable grasp; it never returns NaN or inf for finite input (capped at ``COST_CAP``).
    """
    hess = np.asarray(hess, dtype=float)
    k0 = np.asarray(k0, dtype=float)
    k0 = np.diag(k0) if k0.ndim == 1 else k0
    scale = np.max(np.abs(hess), axis=(-1, -2))
    scale = np.where(scale > 0, scale, 1.0)
    # det(H K0⁻¹) = scale³ det(H/scale) / det K0, evaluated in logs to avoid overflow.
    det_unit = _det3(hess / scale[..., None, None] @ np.linalg.inv(k0))
    with np.errstate(divide="ignore"):
        log_abs = 3.0 * np.log(scale) + np.log(np.abs(det_unit))
    log_eps = np.log(STABILITY_EPS)
    stable = (det_unit > 0) & (log_abs > log_eps)
    # Linear branch: −log ε + 1 − d/ε with d/ε = ±exp(log|d| − log ε), capped.
    ratio = np.exp(np.minimum(log_abs - log_eps, np.log(COST_CAP)))
    barrier = -log_eps + 1.0 - np.sign(det_unit) * ratio
    return np.where(stable, -log_abs, np.minimum(barrier, COST_CAP))


def terminal_weight(length: float) -> np.ndarray:
    """``Σ = diag(1, 1, L²)``: makes the angle commensurate with length in Eq. Phiz.

    An orientation error ``Δθ`` then counts as the arc ``L·Δθ`` that a point at distance
    ``L`` from the body origin sweeps; a natural ``L`` is the grasped part's half width, so a
    1 mm offset and a rotation that moves the part's edge by 1 mm cost the same.
    """
    return np.diag([1.0, 1.0, float(length) ** 2])


def terminal_cost(z_T: np.ndarray, z_tgt: np.ndarray, weight: np.ndarray, d0: float) -> np.ndarray:
    """``Φ = ‖z(T) − z_tgt‖²_Σ / d0²`` (Eq. Phiz), shape ``(...)``.

    ``weight`` is ``Σ``, a ``(3, 3)`` matrix or its diagonal ``(3,)``; see
    :func:`terminal_weight` for how ``θ`` is made commensurate with length.  The angle
    difference is wrapped to ``[−π, π)``.
    """
    dz = np.asarray(z_T, dtype=float) - np.asarray(z_tgt, dtype=float)
    dz = np.concatenate([dz[..., :2], (dz[..., 2:] + np.pi) % (2 * np.pi) - np.pi], axis=-1)
    w = np.asarray(weight, dtype=float)
    w = np.diag(w) if w.ndim == 1 else w
    scale = np.maximum(np.max(np.abs(dz), axis=-1), 1e-300)
    unit = dz / scale[..., None]
    quad = np.einsum("...i,ij,...j->...", unit, w, unit)
    with np.errstate(over="ignore", invalid="ignore"):
        phi = np.minimum(quad * (scale / d0) ** 2, COST_CAP)
    return np.where(quad == 0, 0.0, phi)


def capture_scale(chamfer: float, clearance: float, d0: float) -> float:
    """``C = (2c + clearance)² / d0²``: the squared width of a bore's mouth in units of ``d0``.

    A tip that ends within the mouth (chamfer ``c`` either side of the ``clearance``) can still
    be guided in; one that ends farther away has missed, however far.  ``C`` is the scale at
    which :func:`tip_terminal_cost` stops growing: fixed by the geometry, fitted to nothing.
    """
    if not (chamfer > 0 and clearance >= 0 and d0 > 0):
        raise ValueError(
            f"capture_scale needs chamfer > 0, clearance >= 0 and d0 > 0 (m), got "
            f"{chamfer!r}, {clearance!r}, {d0!r}"
        )
    return ((2.0 * chamfer + clearance) / d0) ** 2


def tip_terminal_cost(
    z_T: np.ndarray,
    z_tgt: np.ndarray,
    tips: np.ndarray,
    d0: float,
    capture: float | None = None,
) -> np.ndarray:
    """The terminal cost measured where the task is judged: at every peg tip, shape ``(...)``.

    ``tips (M, 2)`` are the tip points in the object frame; each is compared with where it
    lies at ``z_tgt``, the full insertion (the bore point it must reach):
    ``Φ_j = ‖p_j(z(T)) − p_j(z_tgt)‖² / d0²`` with ``p_j(z) = p + R(θ) ᴾp_j`` (the transform of
    Eq. arm2center).  With ``capture = C`` each peg's term saturates,
    ``Φ = Σ_j C (1 − exp(−Φ_j / C))``: quadratic (``≈ Φ_j``) for a tip within the mouth of
    its bore, and bounded by ``C`` per peg for a miss, so that an expectation over scenarios
    (Eq. eq:cost) is not dominated by how far the far misses are.  ``capture=None`` is the
    unsaturated sum ``Σ_j Φ_j``.

    This replaces Eq. Phiz (:func:`terminal_cost`), which measures the error at the grasp
    centre and so sees a rotation about it only through ``Σ``'s angle weight: a departure from
    the paper, for a grasp far above the tips.
    """
    tips = np.asarray(tips, dtype=float).reshape(-1, 2)
    miss = model.contact_points(z_T, tips) - model.contact_points(z_tgt, tips)
    e, scale = _scaled(miss, np.zeros_like(miss))
    with np.errstate(over="ignore", invalid="ignore"):
        per_tip = np.minimum(np.sum(e * e, axis=-1) * (np.asarray(scale) / d0) ** 2, COST_CAP)
    if capture is not None:
        per_tip = capture * -np.expm1(-per_tip / capture)
    return np.minimum(np.sum(per_tip, axis=-1), COST_CAP)


def regularisation_cost(theta: np.ndarray) -> np.ndarray:
    """``|Θ|²``, the squared Euclidean norm of the DMP weights (Eq. J_i, last term).

    ``theta`` has shape ``(..., K, P)``; the result has shape ``(...)``.
    """
    theta = np.asarray(theta, dtype=float)
    return np.sum(theta * theta, axis=(-1, -2))


@dataclass(frozen=True)
class CostParams:
    """Weights and constants of Eq. J_i.

    ``alpha`` = (α1 … α5) for terminal, friction, squeeze, stability and regularisation.
    ``mu``: friction coefficient per contact (scalar or ``(N,)``).  ``d0``: length scale,
    ``l0``: intended squeeze depth (both m).  ``k0``: reference stiffness diagonal
    ``(k_t, k_t, k_r)``.  ``terminal``: the weight ``Σ`` of Eq. Phiz (diagonal or matrix).
    ``terminal_space``: one of :data:`TERMINAL_SPACES`; with ``tip``, ``tips`` (the tips'
    object-frame points, ``((x, y), ...)``) and ``capture`` (the saturation scale ``C`` of
    :func:`tip_terminal_cost`, or None for the unsaturated form) define the terminal term and
    ``terminal`` is unused.
    """

    alpha: tuple[float, float, float, float, float] = (1.0, 1.0, 1.0, 1.0, 1e-3)
    mu: float | tuple[float, ...] = 0.6
    d0: float = 1e-3
    l0: float = 25e-3
    k0: tuple[float, float, float] = (1e4, 1e4, 10.0)
    terminal: tuple[float, ...] = field(default=(1.0, 1.0, 0.039**2))
    terminal_space: str = "pose"
    tips: tuple[tuple[float, float], ...] = ()
    capture: float | None = None

    def __post_init__(self):
        if self.terminal_space not in TERMINAL_SPACES:
            raise ValueError(
                f"terminal_space must be one of {', '.join(TERMINAL_SPACES)}, "
                f"got {self.terminal_space!r}"
            )
        if self.terminal_space == "tip":
            tips = np.asarray(self.tips, dtype=float)
            if tips.ndim != 2 or tips.shape[1] != 2 or not len(tips) or not np.isfinite(tips).all():
                raise ValueError(
                    f"tips must be one or more finite (x, y) points (m), got {self.tips!r}"
                )
            if self.capture is not None and not (0 < self.capture < COST_CAP):
                raise ValueError(f"capture must be positive or None, got {self.capture!r}")
        if len(self.alpha) != 5 or any(a < 0 for a in self.alpha):
            raise ValueError(f"alpha must be five non-negative weights, got {self.alpha!r}")
        if np.any(np.asarray(self.mu) < 0):
            raise ValueError(f"mu must be >= 0, got {self.mu!r}")
        for name in ("d0", "l0"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive (metres), got {getattr(self, name)!r}")
        if len(self.k0) != 3 or any(k <= 0 for k in self.k0):
            raise ValueError(
                f"k0 must be three positive stiffnesses (k_t, k_t, k_r), got {self.k0!r}"
            )


def running_integrands(
    z: np.ndarray, u: np.ndarray, *, points: np.ndarray, normals: np.ndarray, k, params: CostParams
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The integrands of Eq. J_i's running terms, unweighted and summed over each sample's
    contacts: ``(friction, squeeze, stability)``, each ``(..., T)`` for poses ``z (..., T, 3)``
    and controls ``u (..., T, N, 2)``; contact points, normals and ``∂zzW`` those of the model
    at ``z(t)`` (Eq. arm2center).  :func:`total_cost` integrates them over a trajectory; a
    stepped episode prices them one step at a time."""
    c = model.contact_points(z, points)
    n = model.contact_normals(z, normals)
    friction = np.sum(friction_cost(params.mu, n, u, c, params.d0), axis=(-1, -2))
    squeeze = np.sum(squeeze_cost(u, c, params.l0, params.d0), axis=(-1, -2))
    stability = np.sum(stability_cost(model.hessian_zz(z, u, points, k), params.k0), axis=-1)
    return friction, squeeze, stability


def total_cost(
    z: np.ndarray,
    u: np.ndarray,
    theta: np.ndarray,
    z_tgt: np.ndarray,
    *,
    points: np.ndarray,
    normals: np.ndarray,
    k,
    dt: float,
    params: CostParams = CostParams(),
) -> dict[str, np.ndarray]:
    """``J`` of Eq. J_i over a sampled trajectory, with each term labelled.

    The terminal term is Eq. Phiz or, with ``params.terminal_space == "tip"``, the tips'
    (:func:`tip_terminal_cost`).

    Shapes: ``z (..., T, 3)`` body poses, ``u (..., T, N, 2)`` controls, ``theta (..., K, P)``
    DMP weights, ``z_tgt (..., 3)`` target pose.  ``points``/``normals`` are the body-frame
    contact points and outward normals, ``k`` the spring stiffness (see :mod:`mcexp.core.model`).
    Time integrals are sums over the ``T`` samples times ``dt``.  Contact points, normals and
    ``∂zzW`` are those of the model at ``z(t)`` (Eq. arm2center).

    Returns a dict keyed by :data:`COMPONENTS` (total first), each ``(...)``; every
    component is already multiplied by its ``α``, so ``total`` is their sum.
    """
    z, u = np.asarray(z, dtype=float), np.asarray(u, dtype=float)
    a1, a2, a3, a4, a5 = params.alpha
    if params.terminal_space == "tip":
        phi = tip_terminal_cost(z[..., -1, :], z_tgt, params.tips, params.d0, params.capture)
    else:
        phi = terminal_cost(z[..., -1, :], z_tgt, params.terminal, params.d0)
    friction, squeeze, stability = running_integrands(
        z, u, points=points, normals=normals, k=k, params=params
    )
    terms = {
        "terminal": a1 * phi,
        "friction": a2 * dt * friction,
        "squeeze": a3 * dt * squeeze,
        "stability": a4 * dt * stability,
        "regularisation": a5 * regularisation_cost(theta),
    }
    total = sum(terms.values())
    return {"total": np.minimum(total, COST_CAP), **terms}
